// Faults every tool must survive (docs/DESIGN.md §10 "Errors and robustness"): outputs that
// cannot be written and scenes that are empty are refused at once, before any computation;
// an output that another process is writing is refused naming that process; a failing write
// (full disk, I/O error) stops the tool with one line and leaves nothing that looks complete.
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <catch2/catch.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "output_guard.hpp"
#include "tests/support/tmpfs.hpp"
#include "tests/support/tool_run.hpp"

using vc::testing::exists;
using vc::testing::Result;

namespace {
std::string tmp(const std::string& name) { return vc::testing::tmp_path("faults", name); }

const char* kBox =
    "[geometry]\nkind = \"box\"\nbox = [6.0, 6.0, 12.0]\n[particles]\ncount = 40\n[run]\nthreads = "
    "1\n";

// 27 particles on a loose lattice in the box above (a table of simulate run's --init).
std::string bed(const std::string& name) {
  std::string t;
  for (int k = 0; k < 27; ++k) {
    const double x = (k % 3 + 1) * 1.5e-3, y = (k / 3 % 3 + 1) * 1.5e-3, z = (k / 9 + 1) * 1.5e-3;
    t += std::to_string(x) + " " + std::to_string(y) + " " + std::to_string(z) +
         " 0 0 0 0 0 0 0.0005\n";
  }
  return vc::testing::write_file(tmp(name), t);
}

struct Timed {
  Result r;
  double seconds;
};
Timed timed(const std::string& tool, const std::string& args) {
  const auto t0 = std::chrono::steady_clock::now();
  Result r = vc::testing::run_tool(tool, args);
  return {r, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()};
}

// One line "tool: error: ...", exit 1, naming `what`, fast, and nothing left at `out`.
void require_refused(const std::string& tool, const std::string& args, const std::string& what,
                     const std::string& out) {
  const Timed t = timed(tool, args);
  INFO(tool << " " << args << "\n-> rc " << t.r.code << ", " << t.seconds
            << " s, stderr: " << t.r.err);
  CHECK(t.r.code == 1);
  CHECK(t.r.err.rfind(tool + ": error: ", 0) == 0);
  CHECK(vc::testing::count_lines(t.r.err) == 1);
  CHECK(t.r.err.find(what) != std::string::npos);
  CHECK(t.seconds < 3.0);  // refused before any computation (a pack or run takes far longer)
  if (!out.empty()) {
    CHECK_FALSE(exists(out));
    CHECK_FALSE(exists(out + ".tmp"));
    CHECK_FALSE(exists(out + ".lock"));
  }
}
}  // namespace

TEST_CASE(
    "an output that cannot be written is refused before any computation, every tool and output",
    "[faults][failfast]") {
  const std::string scene = vc::testing::write_file(tmp("box.toml"), kBox), init = bed("bed.tsv");
  const std::string nodir = "/nonexistent_vanecell_dir/x.h5";
  const std::string under_file = scene + "/x.h5";  // a path below a regular file
  const std::string good = tmp("good.h5");
  std::remove(good.c_str());
  for (const std::string& bad : {nodir, under_file}) {
    INFO("unwritable output " << bad);
    // simulate pack pours and settles for a while when it can write: refused at once here
    require_refused("simulate", "pack --scene " + scene + " --out " + bad + " --quiet", bad, "");
    const std::string run = "run --scene " + scene + " --init " + init + " --steps 200000 --quiet";
    require_refused("simulate", run + " --out " + bad, bad, "");
    require_refused("simulate", run + " --out " + good + " --checkpoint " + bad, bad, good);
    require_refused("average", "--in " + scene + " --out " + bad, bad, "");
    require_refused("fit", "--fields " + scene + " --out " + bad, bad, "");
    require_refused("fit", "--fields " + scene + " --out " + good + " --tsv " + bad, bad, good);
    require_refused("fit", "curves --tsv " + bad, bad, "");
    const std::string prof =
        "--Ri 10 --Ro 30 --d 0.001 --velocity-coeffs 0,-0.1,0 --vref 0.01 --T-inner 1e-4 --L 2";
    require_refused("solve_profile", prof + " --out " + bad, bad, "");
    require_refused("solve_profile", prof + " --out " + good + " --tsv " + bad, bad, good);
  }
  // a folder is not an output; one file named as two outputs is refused
  require_refused("average", "--in " + scene + " --out /tmp", "is a folder", "");
  require_refused("fit", "--fields " + scene + " --out " + good + " --tsv " + good,
                  "two different outputs", good);
  std::remove(scene.c_str());
  std::remove(init.c_str());
}

TEST_CASE("an empty, whitespace-only or geometry-less scene is refused with one line",
          "[faults][failfast]") {
  const std::string init = bed("bed2.tsv");
  const struct {
    const char* name;
    const char* text;
    const char* what;
  } cases[] = {
      {"empty.toml", "", "is empty"},
      {"blank.toml", "  \n\t\n\n   \n", "is empty"},
      {"comments.toml", "# a scene\n   # nothing else\n", "is empty"},
      {"nogeom.toml", "[run]\nthreads = 1\n[particles]\ncount = 10\n", "no [geometry]"},
  };
  for (const auto& c : cases) {
    const std::string scene = vc::testing::write_file(tmp(c.name), c.text), out = tmp("s.h5");
    INFO(c.name);
    require_refused("simulate", "pack --scene " + scene + " --out " + out + " --quiet", c.what,
                    out);
    require_refused(
        "simulate",
        "run --scene " + scene + " --init " + init + " --steps 10 --out " + out + " --quiet", scene,
        out);
    std::remove(scene.c_str());
  }
  // a dotted geometry key is a geometry too
  const std::string dotted = vc::testing::write_file(
      tmp("dotted.toml"), "geometry.kind = \"box\"\ngeometry.box = [6.0, 6.0, 12.0]\n");
  const std::string out = tmp("dotted.h5");
  const Result r = vc::testing::run_tool("simulate", "run --scene " + dotted + " --init " + init +
                                                         " --steps 20 --sample-every 10 --out " +
                                                         out + " --quiet");
  INFO(r.err);
  CHECK(r.code == 0);
  CHECK(exists(out));
  for (const auto& p : {dotted, out, tmp("dotted.xdmf"), init}) std::remove(p.c_str());
}

TEST_CASE("inputs of the wrong kind are refused before any computation", "[faults][failfast]") {
  const std::string notes = vc::testing::write_file(tmp("notes.txt"), "not an HDF5 file\n"),
                    out = tmp("o.h5");
  require_refused("average", "--in " + notes + " --out " + out + " --quiet", notes, out);
  require_refused("fit", "--fields " + notes + " --out " + out, notes, out);
  require_refused("solve_profile", "--fields " + notes + " --out " + out, notes, out);
  require_refused("solve_profile", "--fields " + notes + " --closures " + notes + " --out " + out,
                  notes, out);
  std::remove(notes.c_str());
}

TEST_CASE(
    "an output being written by another process is refused naming it; a stale lock is taken over",
    "[faults][lock]") {
  const std::string out = tmp("locked.h5"), tsv = tmp("locked.tsv");
  const std::string prof =
      "--Ri 10 --Ro 30 --d 0.001 --velocity-coeffs 0,-0.1,0 --vref 0.01 --T-inner 1e-4 --L 2";
  {
    // this process holds the output: a second writer is refused, the lock names this pid
    vc::OutputClaim held{out};
    CHECK(exists(vc::lock_path(out)));
    require_refused("solve_profile", prof + " --out " + out,
                    "another process is writing this output (pid " + std::to_string(getpid()), "");
    CHECK_FALSE(exists(out));
    // the refusal leaves the holder's lock alone
    CHECK(exists(vc::lock_path(out)));
    CHECK_THROWS_WITH(vc::OutputClaim({tsv, out}), Catch::Contains("another process"));
    CHECK_FALSE(exists(vc::lock_path(tsv)));  // a claim that fails releases what it took
  }
  CHECK_FALSE(exists(vc::lock_path(out)));  // released and removed with the claim
  // a lock file left by a killed process is not locked: taken over, then removed
  vc::testing::write_file(vc::lock_path(out), "pid 999999: simulate run (killed)\n");
  const Result r = vc::testing::run_tool("solve_profile", prof + " --out " + out + " --tsv " + tsv);
  INFO(r.err);
  CHECK(r.code == 0);
  CHECK(exists(out));
  CHECK(exists(tsv));
  CHECK_FALSE(exists(vc::lock_path(out)));
  CHECK_FALSE(exists(vc::lock_path(tsv)));
  std::remove(out.c_str());
  std::remove(tsv.c_str());
}

TEST_CASE("two simulate runs given the same --checkpoint: the second is refused naming the first",
          "[faults][lock]") {
  const std::string scene = vc::testing::write_file(tmp("lbox.toml"), kBox), init = bed("lbed.tsv");
  const std::string ck = tmp("shared.ck"), out1 = tmp("first.h5"), out2 = tmp("second.h5");
  const std::string sim = std::string(VANECELL_BIN_DIR) + "/simulate";
  const std::string args = " run --scene " + scene + " --init " + init +
                           " --steps 4000000 --sample-every 1000000 --quiet";
  const pid_t pid = vc::testing::spawn("exec " + sim + args + " --out " + out1 + " --checkpoint " +
                                       ck + " --checkpoint-every 100000");
  REQUIRE(pid >= 0);
  for (int w = 0; w < 2000 && !exists(vc::lock_path(ck)); ++w) usleep(5000);
  REQUIRE(exists(vc::lock_path(ck)));
  require_refused("simulate",
                  args.substr(1) + " --out " + out2 + " --checkpoint " + ck + " --resume",
                  "another process is writing this output (pid " + std::to_string(pid), out2);
  // the first run is untouched by the refusal: it still holds its lock
  CHECK(waitpid(pid, nullptr, WNOHANG) == 0);
  CHECK(exists(vc::lock_path(ck)));
  const int status = vc::testing::end_child(pid, SIGTERM);
  CHECK(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 75);  // interrupted with its checkpoint written
  CHECK_FALSE(exists(vc::lock_path(ck)));
  for (long k = 0; k < 4; ++k) std::remove((ck + ".seg" + std::to_string(k)).c_str());
  for (const auto& p : {scene, init, ck}) std::remove(p.c_str());
}

namespace {
// Runs tool with the n-th HDF5 write failing (VANECELL_FAIL_WRITE, common/fault.hpp).
Result with_failing_write(int n, const std::string& tool, const std::string& args) {
  setenv("VANECELL_FAIL_WRITE", std::to_string(n).c_str(), 1);
  Result r = vc::testing::run_tool(tool, args);
  unsetenv("VANECELL_FAIL_WRITE");
  return r;
}

// Every write in turn fails: one line naming the output and the reason, exit 1, nothing left;
// returns how many writes failed that way before the tool got through (rc 0).
int sweep_writes(const std::string& tool, const std::string& args,
                 const std::vector<std::string>& outs, int max_n) {
  int failed = 0;
  for (int n = 1; n <= max_n; ++n) {
    const Result r = with_failing_write(n, tool, args);
    if (r.code == 0) break;
    ++failed;
    INFO(tool << " with write " << n << " failing: rc " << r.code << ", stderr: " << r.err);
    REQUIRE(r.code == 1);
    CHECK(vc::testing::lines_with(r.err, "error:") == 1);  // warnings of the run aside
    CHECK(r.err.find("No space left on device") != std::string::npos);
    CHECK(r.err.find(outs[0]) != std::string::npos);
    for (const auto& o : outs) {
      CHECK_FALSE(exists(o));
      CHECK_FALSE(exists(o + ".tmp"));
      CHECK_FALSE(exists(o + ".lock"));
    }
  }
  return failed;
}
}  // namespace

TEST_CASE(
    "a failing write (injected) stops every tool with one line; nothing that looks complete is "
    "left",
    "[faults][disk]") {
  const std::string out = tmp("fail.h5"), tsv = tmp("fail.tsv");
  const std::string prof =
      "--Ri 10 --Ro 30 --d 0.001 --velocity-coeffs 0,-0.1,0 --vref 0.01 --T-inner 1e-4 --L 2 "
      "--out " +
      out;
  CHECK(sweep_writes("solve_profile", prof + " --tsv " + tsv, {out, tsv}, 200) > 10);
  CHECK(exists(out));  // the sweep ended with a run that got through
  std::remove(out.c_str());
  std::remove(tsv.c_str());
  const std::string scene = vc::testing::write_file(tmp("dbox.toml"), kBox), init = bed("dbed.tsv");
  const std::string run = "run --scene " + scene + " --init " + init +
                          " --steps 40 --sample-every 10 --quiet --out " + out;
  CHECK(sweep_writes("simulate", run, {out}, 400) > 30);
  std::remove(out.c_str());
  std::remove(tmp("fail.xdmf").c_str());
  // average of that run's own output
  const std::string samples = tmp("dsamples.h5"), fields = tmp("dfields.h5");
  REQUIRE(vc::testing::run_tool("simulate", "run --scene " + scene + " --init " + init +
                                                " --steps 40 --sample-every 10 --quiet --out " +
                                                samples)
              .code == 0);
  const Result ok =
      vc::testing::run_tool("average", "--in " + samples + " --out " + fields + " --quiet");
  if (ok.code ==
      0) {  // a box run may have nothing to average (then average's refusal is its own test)
    std::remove(fields.c_str());
    CHECK(sweep_writes("average", "--in " + samples + " --out " + fields + " --quiet", {fields},
                       400) > 10);
  }
  for (const auto& p : {scene, init, samples, fields, tmp("dsamples.xdmf")}) std::remove(p.c_str());
}

TEST_CASE("a full disk (a small tmpfs) stops the tool with one line naming the file",
          "[faults][disk]") {
  const std::string dir = tmp("tmpfs");
  REQUIRE(mkdir(dir.c_str(), 0755) == 0);
  const vc::testing::SmallTmpfs disk(dir, "96k");
  if (!disk.mounted()) {
    WARN(
        "cannot mount a tmpfs here (not root, or no CAP_SYS_ADMIN): the injected-failure test "
        "covers the full disk");
    return;
  }
  const std::string scene = vc::testing::write_file(tmp("fbox.toml"), kBox), init = bed("fbed.tsv");
  const std::string out = dir + "/samples.h5";
  // 27 particles, 400 snapshots of position, velocity, spin and contacts: ~ 0.8 MB
  const Result r =
      vc::testing::run_tool("simulate", "run --scene " + scene + " --init " + init +
                                            " --steps 4000 --sample-every 10 --quiet --out " + out);
  INFO(r.err);
  CHECK(r.code == 1);
  CHECK(vc::testing::count_lines(r.err) == 1);
  CHECK(r.err.rfind("simulate: error: ", 0) == 0);
  CHECK(r.err.find(out) != std::string::npos);
  CHECK(r.err.find("No space left on device") != std::string::npos);
  CHECK_FALSE(exists(out));
  CHECK_FALSE(exists(out + ".tmp"));
  CHECK_FALSE(exists(out + ".lock"));
  std::remove(scene.c_str());
  std::remove(init.c_str());
}
