// Faults of a decomposed run (docs/reliability.md "Decomposed runs"): bin/simulate at 2 ranks
// under the project's launcher (scripts/mpirun.sh), stopped by a signal, resumed from a
// damaged checkpoint generation, failing to write a checkpoint on one rank, and losing a rank.
// Every process signalled is one this test started or a descendant of it. Each resumed run is
// compared with an uninterrupted one: bit for bit at the same rank count. The variants with
// another rank count after a fault are tagged [.slow] (make test-faults-mpi).
#ifdef VC_MPI
#include <hdf5.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "error.hpp"
#include "h5.hpp"
#include "layout.hpp"
#include "simulate/run/checkpoint.hpp"
#include "simulate/run/xdmf.hpp"
#include "tests/support/monitor_stats.hpp"
#include "tests/support/tool_run.hpp"

namespace L = vc::layout::samples;
using vc::sim::domain_path;
using vc::testing::Result;
using Clock = std::chrono::steady_clock;

namespace {
std::string tmp(const std::string& n) { return vc::testing::tmp_path("mpifault", n); }
const std::string kLaunch = std::string(VANECELL_ROOT) + "/scripts/mpirun.sh ";
const std::string kSim = std::string(VANECELL_BIN_DIR) + "/simulate ";

Result launch(int ranks, const std::string& args, const std::string& env = "") {
  return vc::testing::run_command("(" + env + " OMP_NUM_THREADS=1 " + kLaunch +
                                  std::to_string(ranks) + " " + kSim + args + ")");
}
Result sim(const std::string& args) { return vc::testing::run_tool("simulate", args); }

// The tiny two-blade wedge of the MPI run tests, its pack, and the options of a run of
// 40,000 steps (about 4 s at 2 idle cores) with a checkpoint every 2,000 steps.
struct Case {
  std::string scene, pack, ck, out;
  std::string run_args() const {
    return "run --scene " + scene + " --init " + pack +
           " --speed 0.1 --steps 40000 --sample-every 2000 --quiet";
  }
  std::string ck_args() const {
    return run_args() + " --out " + out + " --checkpoint " + ck + " --checkpoint-every 2000";
  }
  void clear() const {
    std::remove(ck.c_str());
    std::remove(out.c_str());
    std::remove(vc::sim::xdmf_path(out).c_str());
    for (long g = 0; g <= 25; ++g) {
      std::remove(domain_path(ck, g, 1).c_str());
      std::remove(vc::sim::segment_path(ck, g).c_str());
    }
  }
};

// The pack and the uninterrupted 2-rank run every resumed one is compared with (made once).
const Case& base() {
  static const Case c = [] {
    Case c;
    c.scene = vc::testing::write_file(
        tmp("wedge.toml"),
        "[geometry]\nkind = \"vane\"\nRi = 4.0\nRo = 12.0\nheight = 6.0\nHm = 5.0\nblades = 6\n"
        "blade_thickness = 1.0\nshaft_radius = 2.0\nwedge_blades = 2\n[run]\nthreads = 1\n");
    c.pack = tmp("pack.h5");
    c.ck = tmp("run.ck");
    c.out = tmp("out.h5");
    REQUIRE(sim("pack --scene " + c.scene + " --out " + c.pack + " --quiet").code == 0);
    const Result r = launch(2, c.run_args() + " --out " + tmp("ref.h5"));
    INFO(r.err);
    REQUIRE(r.code == 0);
    return c;
  }();
  return c;
}

void check_same_as_reference(const std::string& path) {
  auto a = vc::h5::File::open(tmp("ref.h5")), b = vc::h5::File::open(path);
  CHECK(a.read<double>(L::position) == b.read<double>(L::position));
  CHECK(a.read<double>(L::velocity) == b.read<double>(L::velocity));
  CHECK(a.read<double>(L::monitor_vane_torque) == b.read<double>(L::monitor_vane_torque));
  CHECK(a.read<int64_t>(L::contact_i) == b.read<int64_t>(L::contact_i));
}

// Direct children of a process (Linux /proc).
std::vector<pid_t> children(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/task/" + std::to_string(pid) + "/children");
  std::vector<pid_t> out;
  for (long c; f >> c;) out.push_back(static_cast<pid_t>(c));
  return out;
}
// Every descendant of a process.
std::vector<pid_t> descendants(pid_t pid) {
  std::vector<pid_t> out;
  for (pid_t c : children(pid)) {
    out.push_back(c);
    for (pid_t d : descendants(c)) out.push_back(d);
  }
  return out;
}
// The rank an MPI process was started as (from its environment), or -1.
long rank_of(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/environ");
  std::string var;
  while (std::getline(f, var, '\0'))
    if (var.rfind("OMPI_COMM_WORLD_RANK=", 0) == 0) return std::stol(var.substr(21));
  return -1;
}

// Where the raw data of a (contiguous) dataset starts in its file.
size_t data_offset(const std::string& file, const char* dataset) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(f >= 0);
  const hid_t d = H5Dopen2(f, dataset, H5P_DEFAULT);
  REQUIRE(d >= 0);
  const haddr_t at = H5Dget_offset(d);
  H5Dclose(d);
  H5Fclose(f);
  REQUIRE(at != HADDR_UNDEF);
  return static_cast<size_t>(at);
}

// A launch in the background: the launcher's pid (a process group of its own, default
// signal dispositions) and its stderr in a file.
struct Job {
  pid_t pid = -1;
  std::string err_file;
  Job(int ranks, const std::string& args, const std::string& err) : err_file(err) {
    pid = fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
      setpgid(0, 0);
      for (int s : {SIGINT, SIGTERM, SIGHUP, SIGUSR1}) ::signal(s, SIG_DFL);
      const std::string cmd = "OMP_NUM_THREADS=1 exec " + kLaunch + std::to_string(ranks) + " " +
                              kSim + args + " >/dev/null 2>" + err;
      execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
  }
  // Waits up to `limit` s for the launcher to end; its exit status (128 + signal if killed),
  // or -1 if it is still running (then it and every process below it are killed).
  int wait(double limit) {
    const auto t0 = Clock::now();
    int status = 0;
    while (std::chrono::duration<double>(Clock::now() - t0).count() < limit) {
      if (waitpid(pid, &status, WNOHANG) == pid)
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    kill_all();
    return -1;
  }
  void kill_all() {
    for (pid_t d : descendants(pid)) kill(d, SIGKILL);
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
  }
  std::string err() const { return vc::testing::slurp(err_file); }
};

// Waits until `file` exists (a checkpoint generation written), up to 120 s.
void await(const std::string& file) {
  const auto t0 = Clock::now();
  while (!vc::testing::exists(file) && Clock::now() - t0 < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  REQUIRE(vc::testing::exists(file));
}

// A checkpoint of generation >= 2 left by SIGTERM to the launcher (exit 75).
long interrupted_checkpoint(const Case& c) {
  c.clear();
  Job job(2, c.ck_args(), tmp("stop.err"));
  await(domain_path(c.ck, 2, 1));
  kill(job.pid, SIGTERM);
  const int rc = job.wait(60);
  INFO(job.err());
  REQUIRE(rc == vc::kExitInterrupted);
  return vc::sim::read_checkpoint(c.ck).generation;
}

}  // namespace

TEST_CASE("SIGTERM or SIGINT to the launcher: every rank checkpoints, exit 75, identical resume",
          "[mpi][faults][checkpoint]") {
  const Case& c = base();
  for (int sig : {SIGTERM, SIGINT}) {
    INFO("signal " << sig);
    c.clear();
    Job job(2, c.ck_args(), tmp("sig.err"));
    await(domain_path(c.ck, 2, 1));
    kill(job.pid, sig);
    const int rc = job.wait(60);
    const std::string err = job.err();
    INFO(err);
    CHECK(rc == vc::kExitInterrupted);
    // one line (rank 0's): where it stopped and how to continue
    CHECK(vc::testing::lines_with(err, "simulate:") == 1);
    CHECK(vc::testing::lines_with(err, "checkpoint " + c.ck + " written") == 1);
    CHECK(vc::testing::lines_with(err, "--resume") == 1);
    CHECK_FALSE(vc::testing::exists(c.out));
    // the final checkpoint names a complete generation: F and rank 1's file of it
    const auto ck = vc::sim::read_checkpoint(c.ck);
    CHECK(ck.ranks == 2);
    CHECK(vc::testing::exists(domain_path(c.ck, ck.generation, 1)));
    const Result r = launch(2, c.ck_args() + " --resume");
    INFO(r.err);
    REQUIRE(r.code == 0);
    check_same_as_reference(c.out);
    CHECK_FALSE(vc::testing::exists(c.ck));
  }
  c.clear();
}

TEST_CASE("a damaged rank file of a checkpoint is refused in one line from rank 0",
          "[mpi][faults][checkpoint][reject]") {
  const Case& c = base();
  const long gen = interrupted_checkpoint(c);
  const std::string rank_file = domain_path(c.ck, gen, 1), saved = tmp("rank1.saved");
  REQUIRE(vc::testing::run_command("cp " + rank_file + " " + saved).code == 0);
  const std::string bytes = vc::testing::slurp(saved);
  REQUIRE(bytes.size() > 1000);
  auto restore = [&] {
    REQUIRE(vc::testing::run_command("cp " + saved + " " + rank_file).code == 0);
  };
  auto refused = [&](const std::string& what, const std::string& says) {
    INFO(what);
    const Result r = launch(2, c.ck_args() + " --resume");
    INFO(r.err);
    CHECK(r.code != 0);
    CHECK(r.code != vc::kExitInterrupted);
    CHECK(vc::testing::count_lines(r.err) == 1);  // no MPI_ABORT banner or Open MPI log
    CHECK(vc::testing::lines_with(r.err, "simulate: error: rank 1: checkpoint " + rank_file) == 1);
    CHECK(r.err.find(says) != std::string::npos);
    CHECK(r.err.find("generation " + std::to_string(gen) + " of " + c.ck) != std::string::npos);
    CHECK_FALSE(vc::testing::exists(c.out));
    CHECK(vc::testing::exists(c.ck));  // a refused resume changes nothing
  };
  {  // three bytes flipped in the middle of the particles' x (the middle of the file may be
     // free space HDF5 never reads)
    const size_t at = data_offset(saved, "/engine/particles/x") + 8 * 100 + 3;
    REQUIRE(at + 3 < bytes.size());
    std::string flipped = bytes;
    for (size_t k = 0; k < 3; ++k) flipped[at + k] ^= 0x5a;
    vc::testing::write_file(rank_file, flipped);
    refused("bit flip", "checksum mismatch");
  }
  vc::testing::write_file(rank_file, bytes.substr(0, bytes.size() / 3));
  refused("truncated", "truncated or corrupt");
  std::remove(rank_file.c_str());
  refused("missing", "is missing");
  // the intact file back: the resume goes on, identical to the uninterrupted run
  restore();
  const Result r = launch(2, c.ck_args() + " --resume");
  INFO(r.err);
  REQUIRE(r.code == 0);
  check_same_as_reference(c.out);
  c.clear();
  std::remove(saved.c_str());
}

TEST_CASE("a full disk on one rank during a checkpoint keeps the previous generation",
          "[mpi][faults][checkpoint]") {
  const Case& c = base();
  c.clear();
  // rank 1 writes only its checkpoint files (about 50 HDF5 writes each, measured): its
  // 250th write fails within its 4th or 5th checkpoint, as ENOSPC would
  const Result r = launch(2, c.ck_args(), "VANECELL_FAIL_WRITE=250 VANECELL_FAIL_RANK=1");
  INFO(r.err);
  CHECK(r.code == 1);
  CHECK(vc::testing::count_lines(r.err) == 1);
  CHECK(vc::testing::lines_with(r.err, "simulate: error: rank 1: ") == 1);
  CHECK(r.err.find("No space left on device") != std::string::npos);
  CHECK_FALSE(vc::testing::exists(c.out));
  // F still names the last complete generation, whose files are all there; nothing of the
  // failed one is left
  const auto ck = vc::sim::read_checkpoint(c.ck);
  REQUIRE(ck.generation >= 2);
  CHECK(r.err.find(domain_path(c.ck, ck.generation + 1, 1)) != std::string::npos);  // the file
  CHECK(r.err.find("still names generation " + std::to_string(ck.generation)) != std::string::npos);
  CHECK(vc::testing::exists(domain_path(c.ck, ck.generation, 1)));
  CHECK_FALSE(vc::testing::exists(domain_path(c.ck, ck.generation + 1, 1)));
  CHECK_FALSE(vc::testing::exists(domain_path(c.ck, ck.generation + 1, 1) + ".tmp"));
  const Result res = launch(2, c.ck_args() + " --resume");
  INFO(res.err);
  REQUIRE(res.code == 0);
  check_same_as_reference(c.out);
  c.clear();
}

namespace {
// Runs the case until its second checkpoint, then SIGKILLs rank 1 alone; returns the
// seconds from the kill to the end of the launcher.
double lose_rank_1(const Case& c) {
  c.clear();
  Job job(2, c.ck_args(), tmp("lost.err"));
  await(domain_path(c.ck, 2, 1));
  pid_t victim = -1;
  for (pid_t d : descendants(job.pid))
    if (rank_of(d) == 1) victim = d;
  if (victim < 0) job.kill_all();
  REQUIRE(victim > 0);
  const auto t0 = Clock::now();
  kill(victim, SIGKILL);
  const int rc = job.wait(60);
  const double took = std::chrono::duration<double>(Clock::now() - t0).count();
  INFO(job.err());
  CHECK(rc != 0);
  for (pid_t d : descendants(job.pid)) kill(d, SIGKILL);  // (none should be left)
  CHECK_FALSE(vc::testing::exists(c.out));                // nothing complete-looking
  return took;
}
}  // namespace

TEST_CASE("a lost rank ends the job within 15 s and the checkpoint resumes identically",
          "[mpi][faults][checkpoint]") {
  const Case& c = base();
  const double took = lose_rank_1(c);
  CHECK(took < 15);
  const Result r = launch(2, c.ck_args() + " --resume");
  INFO(r.err);
  REQUIRE(r.code == 0);
  check_same_as_reference(c.out);
  c.clear();
}

TEST_CASE("after a lost rank, a resume at 1 or 4 ranks continues the same flow",
          "[mpi][faults][checkpoint][.slow]") {
  const Case& c = base();
  for (int ranks : {1, 4}) {
    INFO("resumed at " << ranks << " ranks");
    CHECK(lose_rank_1(c) < 15);
    const Result r = ranks == 1 ? sim(c.ck_args() + " --resume --run.threads 1")
                                : launch(ranks, c.ck_args() + " --resume");
    INFO(r.err);
    REQUIRE(r.code == 0);
    // another rank count sums forces in another order: another realisation of the same
    // flow; the late means agree within the bounds (and for the reasons) of the whole-group
    // kill in tests/simulate/test_mpi_run.cpp
    for (const char* ds : {L::monitor_kinetic_energy, L::monitor_vane_torque}) {
      const auto ma = vc::testing::mean_late(tmp("ref.h5"), ds),
                 mb = vc::testing::mean_late(c.out, ds);
      const double se = std::hypot(ma[1], mb[1]);
      INFO(ds << ": " << ma[0] << " +- " << ma[1] << " against " << mb[0] << " +- " << mb[1]);
      CHECK(ma[2] == mb[2]);
      CHECK(std::fabs(mb[0] - ma[0]) < std::max(5.04 * se, 0.2 * std::fabs(ma[0])));
      CHECK(se < 0.2 * std::fabs(ma[0]));
    }
    c.clear();
  }
}
#endif
