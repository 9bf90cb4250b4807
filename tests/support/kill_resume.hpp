// The kill-and-resume check of a cell: a run killed by SIGKILL after its third checkpoint
// and resumed with --resume must write, bit for bit, what the same run uninterrupted writes.
// The run is 24,000 steps from a fresh pack of the scene, checkpointed every 3,000 steps.
#pragma once
#include <catch2/catch.hpp>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <string>

#include "h5.hpp"
#include "simulate/run/checkpoint.hpp"
#include "tests/support/tool_run.hpp"

namespace vc::testing {

/// The two samples files (uninterrupted, killed and resumed) of a run of `scene_text`; temporary
/// files under tmp_path(tag, ...). remove_kill_resume() deletes them.
struct KillResume {
  std::string scene, pack, ref, out;
};

inline KillResume kill_and_resume(const std::string& tag, const std::string& scene_text) {
  const std::string sim = std::string(VANECELL_BIN_DIR) + "/simulate";
  const std::string env = "OMP_WAIT_POLICY=passive ";
  KillResume k{tmp_path(tag, "ck.toml"), tmp_path(tag, "ck_pack.h5"), tmp_path(tag, "ck_ref.h5"),
               tmp_path(tag, "ck_out.h5")};
  write_file(k.scene, scene_text);
  REQUIRE(std::system(
              (env + sim + " pack --scene " + k.scene + " --out " + k.pack + " --quiet").c_str()) ==
          0);
  const std::string args = " run --scene " + k.scene + " --init " + k.pack +
                           " --steps 24000 --sample-every 4000 --quiet";
  const std::string ck = tmp_path(tag, "ck_run.ck");
  REQUIRE(std::system((env + sim + args + " --out " + k.ref).c_str()) == 0);
  std::remove(k.out.c_str());
  std::remove((k.out + ".lock").c_str());
  std::remove(ck.c_str());
  const std::string opts = " --out " + k.out + " --checkpoint " + ck + " --checkpoint-every 3000";
  const pid_t pid = spawn(env + "exec " + sim + args + opts + " 2>/dev/null");
  REQUIRE(pid >= 0);
  wait_until([&] { return vc::sim::checkpoint_steps(ck) >= 9000; }, std::chrono::seconds(300),
             std::chrono::milliseconds(5));
  const int status = end_child(pid, SIGKILL);
  REQUIRE(WIFSIGNALED(status));
  REQUIRE(vc::sim::checkpoint_steps(ck) >= 9000);
  REQUIRE(std::system((env + sim + args + opts + " --resume").c_str()) == 0);
  std::remove(ck.c_str());
  return k;
}

/// Every dataset of `doubles` is the same bits in both files.
inline void check_same_bits(const std::string& a_path, const std::string& b_path,
                            std::initializer_list<const char*> doubles) {
  auto a = vc::h5::File::open(a_path), b = vc::h5::File::open(b_path);
  for (const char* d : doubles) {
    INFO(d);
    const auto x = a.read<double>(d), y = b.read<double>(d);
    REQUIRE(x.size() == y.size());
    CHECK(std::memcmp(x.data(), y.data(), x.size() * sizeof(double)) == 0);
  }
}

inline void remove_kill_resume(const KillResume& k) {
  for (const auto& p : {k.scene, k.pack, k.ref, k.out}) std::remove(p.c_str());
}

}  // namespace vc::testing
