// simulate run under faults (docs/DESIGN.md §10): SIGTERM/SIGINT write a final checkpoint and
// exit 75 with one line saying how to resume, and --resume continues byte-identically; a
// truncated, altered or foreign checkpoint, and segments that do not match it, are refused
// with one line saying which; a failing write (injected, or a real full tmpfs) leaves the
// earlier checkpoint valid.
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <catch2/catch.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "h5.hpp"
#include "layout.hpp"
#include "simulate/run/checkpoint.hpp"
#include "tests/support/beds.hpp"
#include "tests/support/tmpfs.hpp"
#include "tests/support/tool_run.hpp"

namespace L = vc::layout::samples;
using namespace vc::sim;
using vc::testing::exists;
using vc::testing::Result;

namespace {
std::string tmp(const std::string& name) { return vc::testing::tmp_path("sfault", name); }

std::string write_bed(const std::string& name, int n, uint64_t seed) {
  return vc::testing::write_file(tmp(name), vc::testing::lattice_bed(n, 7, seed));
}

std::string slurp(const std::string& p) { return vc::testing::slurp(p); }
void copy(const std::string& a, const std::string& b) {
  std::ofstream(b, std::ios::binary) << slurp(a);
}

void require_same_datasets(const std::string& a, const std::string& b) {
  auto fa = vc::h5::File::open(a), fb = vc::h5::File::open(b);
  for (const char* d : {L::time, L::position, L::velocity, L::angular_velocity, L::contact_force,
                        L::monitor_time, L::monitor_kinetic_energy, L::monitor_wall_force}) {
    INFO(d);
    const auto x = fa.read<double>(d), y = fb.read<double>(d);
    REQUIRE(x.size() == y.size());
    CHECK(std::memcmp(x.data(), y.data(), x.size() * sizeof(double)) == 0);
  }
  CHECK(fa.read<int64_t>(L::contact_j) == fb.read<int64_t>(L::contact_j));
  CHECK(fa.read<uint64_t>(L::contact_offset) == fb.read<uint64_t>(L::contact_offset));
}

struct Fixture {
  std::string sim = std::string(VANECELL_BIN_DIR) + "/simulate";
  std::string env = "OMP_WAIT_POLICY=passive ";
  // 392 spheres falling into a box of 9 x 9 x 24 d, stepped on two threads
  std::string scene = vc::testing::write_file(
      tmp("box.toml"),
      "[geometry]\nkind = \"box\"\nbox = [9.0, 9.0, 24.0]\n[run]\nthreads = 2\nskin = "
      "0.3\ndt_fraction = 0.15\n");
  std::string bed = write_bed("bed.tsv", 392, 5);
  std::string args =
      " run --scene " + scene + " --init " + bed + " --steps 6000 --sample-every 500 --quiet";
  std::string ref = tmp("ref.h5");
  Fixture() {
    // one uninterrupted reference per test process, made by its first fixture and removed
    // at its exit: a file of that name left by an earlier process with the same pid (another
    // build, other bits) is not it
    struct Made {
      std::string path;
      bool done = false;
      ~Made() {
        std::remove(path.c_str());
        std::remove(tmp("ref.xdmf").c_str());
      }
    };
    static Made made{ref};
    if (!made.done) {
      std::remove(ref.c_str());
      REQUIRE(std::system((env + sim + args + " --out " + ref).c_str()) == 0);
      made.done = true;
    }
  }
  // Starts a checkpointed run, sends sig once its checkpoint reaches `step`; exit status and
  // stderr.
  Result interrupted(const std::string& out, const std::string& ck, long step, int sig,
                     const std::string& extra = "") {
    const std::string err = tmp("int.err");
    const pid_t pid =
        vc::testing::spawn(env + "exec " + sim + args + " --out " + out + " --checkpoint " + ck +
                           " --checkpoint-every 1000" + extra + " 2>" + err);
    REQUIRE(pid >= 0);
    vc::testing::wait_until([&] { return checkpoint_steps(ck) >= step; }, std::chrono::seconds(120),
                            std::chrono::milliseconds(5));
    const int status = vc::testing::end_child(pid, sig);
    Result r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.err = slurp(err);
    std::remove(err.c_str());
    return r;
  }
  Result resume(const std::string& out, const std::string& ck, const std::string& extra = "") {
    return run(args + " --out " + out + " --checkpoint " + ck +
               " --checkpoint-every 1000 --resume" + extra);
  }
  Result run(const std::string& a) {
    const std::string err = tmp("run.err");
    Result r;
    const int st = std::system((env + sim + a + " 2>" + err).c_str());
    r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    r.err = slurp(err);
    std::remove(err.c_str());
    return r;
  }
  void clean(const std::string& out, const std::string& ck) {
    for (long k = 0; k < 20; ++k) {
      std::remove(segment_path(ck, k).c_str());
      std::remove((segment_path(ck, k) + ".tmp").c_str());
    }
    std::remove(ck.c_str());
    std::remove(out.c_str());
    std::remove((out.substr(0, out.size() - 3) + ".xdmf").c_str());
  }
};

void require_refused(const Result& r, const std::string& what, const std::string& out) {
  INFO("rc " << r.code << ", stderr: " << r.err);
  CHECK(r.code == 1);
  CHECK(vc::testing::count_lines(r.err) == 1);
  CHECK(r.err.rfind("simulate: error: ", 0) == 0);
  CHECK(r.err.find(what) != std::string::npos);
  CHECK_FALSE(exists(out));
  CHECK_FALSE(exists(out + ".tmp"));
}
}  // namespace

TEST_CASE(
    "SIGTERM writes a final checkpoint, exits 75 saying how to resume; --resume is byte-identical",
    "[faults][signals][checkpoint]") {
  Fixture fx;
  const std::string out = tmp("term.h5"), ck = tmp("term.ck");
  fx.clean(out, ck);
  for (int sig : {SIGTERM, SIGINT}) {
    INFO((sig == SIGTERM ? "SIGTERM" : "SIGINT"));
    const Result r = fx.interrupted(out, ck, sig == SIGTERM ? 1000 : 3000, sig);
    INFO("stderr: " << r.err);
    CHECK(r.code == 75);
    CHECK(vc::testing::count_lines(r.err) == 1);
    CHECK(r.err.find(sig == SIGTERM ? "interrupted by SIGTERM" : "interrupted by SIGINT") !=
          std::string::npos);
    CHECK(r.err.find("--resume") != std::string::npos);
    CHECK(r.err.find(ck) != std::string::npos);
    CHECK_FALSE(exists(out));
    CHECK_FALSE(exists(out + ".tmp"));
    CHECK_FALSE(exists(ck + ".tmp"));
    CHECK_FALSE(exists(ck + ".lock"));
    const long at = checkpoint_steps(ck);
    CHECK(at >=
          (sig == SIGTERM ? 1000 : 3000));  // the final checkpoint, at the step the signal came
    const Result res = fx.resume(out, ck);
    INFO("resume: " << res.err);
    REQUIRE(res.code == 0);
    require_same_datasets(fx.ref, out);
    CHECK_FALSE(exists(ck));
    fx.clean(out, ck);
  }
  // without --checkpoint: nothing to resume, exit 128 + signal, nothing left
  {
    const std::string err = tmp("noc.err");
    // (a run far longer than the wait: it must still be running when the signal comes)
    std::string args = fx.args;
    args.replace(args.find("--steps 6000"), 12, "--steps 600000");
    const pid_t pid =
        vc::testing::spawn(fx.env + "exec " + fx.sim + args + " --out " + out + " 2>" + err);
    for (int w = 0; w < 400 && !exists(out + ".tmp"); ++w) usleep(5000);
    usleep(200000);
    const int status = vc::testing::end_child(pid, SIGTERM);
    const std::string e = slurp(err);
    INFO(e);
    CHECK(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 128 + SIGTERM);
    CHECK(vc::testing::count_lines(e) == 1);
    CHECK(e.find("nothing saved") != std::string::npos);
    CHECK_FALSE(exists(out));
    CHECK_FALSE(exists(out + ".tmp"));
    CHECK_FALSE(exists(out + ".lock"));
    std::remove(err.c_str());
  }
}

TEST_CASE("simulate pack ended by SIGTERM leaves no .tmp and no lock", "[faults][signals]") {
  const std::string scene =
      vc::testing::write_file(tmp("pack.toml"),
                              "[geometry]\nkind = \"box\"\nbox = [16.0, 16.0, "
                              "40.0]\n[particles]\ncount = 3000\n[run]\nthreads = 1\n");
  const std::string out = tmp("pack.h5"), err = tmp("pack.err");
  const pid_t pid =
      vc::testing::spawn("exec " + std::string(VANECELL_BIN_DIR) + "/simulate pack --scene " +
                         scene + " --out " + out + " --quiet 2>" + err);
  for (int w = 0; w < 400 && !exists(out + ".tmp"); ++w) usleep(5000);
  REQUIRE(exists(out + ".tmp"));
  usleep(300000);
  const int status = vc::testing::end_child(pid, SIGTERM);
  INFO(slurp(err));
  CHECK(WIFSIGNALED(status));
  CHECK(WTERMSIG(status) == SIGTERM);
  CHECK(vc::testing::count_lines(slurp(err)) == 1);
  CHECK_FALSE(exists(out));
  CHECK_FALSE(exists(out + ".tmp"));
  CHECK_FALSE(exists(out + ".lock"));
  for (const auto& p : {scene, err}) std::remove(p.c_str());
}

TEST_CASE(
    "truncated, bit-flipped and foreign checkpoints and mismatched segments are refused saying "
    "which",
    "[faults][checkpoint][corrupt]") {
  Fixture fx;
  const std::string out = tmp("c.h5"), ck = tmp("c.ck"), good = tmp("good.ck");
  fx.clean(out, ck);
  const Result r = fx.interrupted(out, ck, 2000, SIGTERM);
  REQUIRE(r.code == 75);
  const Checkpoint c0 = read_checkpoint(ck);
  REQUIRE(c0.segments >= 2);
  copy(ck, good);
  const std::string bytes = slurp(good);
  auto restore = [&] { copy(good, ck); };

  SECTION("truncated") {
    std::ofstream(ck, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() / 2);
    require_refused(fx.resume(out, ck), "truncated or corrupt", out);
  }
  SECTION("a bit flipped in the particle positions") {
    const auto& x = c0.engine.particles.x;
    const std::string pat(reinterpret_cast<const char*>(&x[100]), 3 * sizeof(double));
    const size_t at = bytes.find(pat);
    REQUIRE(at != std::string::npos);
    std::string b = bytes;
    b[at + sizeof(double)] ^= 0x01;  // lowest mantissa bit of x[101]
    std::ofstream(ck, std::ios::binary | std::ios::trunc) << b;
    require_refused(fx.resume(out, ck), "checksum mismatch", out);
  }
  SECTION("another scene") {
    require_refused(fx.resume(out, ck, " --material.friction 0.31"), "another scene", out);
  }
  SECTION("another particle count") {
    const std::string bed2 = write_bed("bed2.tsv", 343, 5);
    std::string a = fx.args;
    a.replace(a.find(fx.bed), fx.bed.size(), bed2);
    require_refused(
        fx.run(a + " --out " + out + " --checkpoint " + ck + " --checkpoint-every 1000 --resume"),
        "another particle count", out);
    std::remove(bed2.c_str());
  }
  SECTION("another contact model") {
    Checkpoint c = c0;
    c.contact_law = "hooke+coulomb";
    write_checkpoint(ck, c);
    require_refused(fx.resume(out, ck), "another contact model", out);
  }
  SECTION("a segment altered, missing, or of another run") {
    const std::string seg = segment_path(ck, 0), seg_good = tmp("seg0.good");
    copy(seg, seg_good);
    {
      auto f = vc::h5::File::open(seg, true);
      auto t = f.read<double>(L::time);
      const auto p = f.read<double>(L::position);
      f.write(L::position, std::vector<double>(p.size(), 0.0), f.shape(L::position));
      (void)t;
    }
    require_refused(fx.resume(out, ck), "does not match", out);
    std::remove(seg.c_str());
    require_refused(fx.resume(out, ck), "is missing", out);
    copy(segment_path(ck, 1), seg);  // the next segment put in its place
    require_refused(fx.resume(out, ck), "does not match", out);
    copy(seg_good, seg);
    std::remove(seg_good.c_str());
  }
  // every refusal left the checkpoint as it was: it resumes, byte-identically
  if (slurp(ck) != bytes) restore();
  const Result res = fx.resume(out, ck);
  INFO(res.err);
  REQUIRE(res.code == 0);
  require_same_datasets(fx.ref, out);
  fx.clean(out, ck);
  std::remove(good.c_str());
}

TEST_CASE("a failing write during a checkpointed run leaves the earlier checkpoint valid",
          "[faults][checkpoint][disk]") {
  Fixture fx;
  const std::string out = tmp("w.h5"), ck = tmp("w.ck");
  bool resumed = false;
  int failures = 0;
  for (int n = 60;; n += 90) {
    fx.clean(out, ck);
    setenv("VANECELL_FAIL_WRITE", std::to_string(n).c_str(), 1);
    const Result r =
        fx.run(fx.args + " --out " + out + " --checkpoint " + ck + " --checkpoint-every 1000");
    unsetenv("VANECELL_FAIL_WRITE");
    if (r.code == 0) break;
    ++failures;
    INFO("write " << n << " failing: " << r.err);
    REQUIRE(r.code == 1);
    CHECK(vc::testing::count_lines(r.err) == 1);
    CHECK(r.err.find("No space left on device") != std::string::npos);
    CHECK((r.err.find(ck) != std::string::npos ||
           r.err.find(out) != std::string::npos));  // names the file
    CHECK_FALSE(exists(out));
    CHECK_FALSE(exists(out + ".tmp"));
    CHECK_FALSE(exists(ck + ".tmp"));
    CHECK_FALSE(exists(ck + ".lock"));
    if (!exists(ck)) continue;  // failed before the first checkpoint
    CHECK_NOTHROW(read_checkpoint(ck));
    if (!resumed && checkpoint_steps(ck) >= 2000) {
      const Result res = fx.resume(out, ck);
      INFO("resume: " << res.err);
      REQUIRE(res.code == 0);
      require_same_datasets(fx.ref, out);
      resumed = true;
    }
  }
  CHECK(failures >= 3);
  CHECK(resumed);
  fx.clean(out, ck);
}

TEST_CASE(
    "a full tmpfs under the checkpoint: one line, the earlier checkpoint stays valid and resumes",
    "[faults][checkpoint][disk]") {
  Fixture fx;
  const std::string dir = tmp("ckfs");
  REQUIRE(mkdir(dir.c_str(), 0755) == 0);
  const vc::testing::SmallTmpfs disk(dir, "4m");
  if (!disk.mounted()) {
    WARN("cannot mount a tmpfs here: the injected write failures cover this case");
    return;
  }
  const std::string out = tmp("full.h5"), ck = dir + "/run.ck";
  const Result r =
      fx.run(fx.args + " --out " + out + " --checkpoint " + ck + " --checkpoint-every 1000");
  INFO(r.err);
  CHECK(r.code == 1);
  CHECK(vc::testing::count_lines(r.err) == 1);
  CHECK(r.err.find("No space left on device") != std::string::npos);
  CHECK(r.err.find(dir) != std::string::npos);
  CHECK_FALSE(exists(out));
  CHECK_FALSE(exists(ck + ".tmp"));
  REQUIRE(exists(ck));
  CHECK_NOTHROW(read_checkpoint(ck));
  // moved to a disk with room, it resumes to the uninterrupted result
  const std::string ck2 = tmp("moved.ck");
  const Checkpoint c = read_checkpoint(ck);
  copy(ck, ck2);
  for (long k = 0; k < c.segments; ++k) copy(segment_path(ck, k), segment_path(ck2, k));
  const Result res = fx.resume(out, ck2);
  INFO("resume: " << res.err);
  CHECK(res.code == 0);
  if (res.code == 0) require_same_datasets(fx.ref, out);
  fx.clean(out, ck2);
}
