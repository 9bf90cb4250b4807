// A real full disk for the fault tests: a small tmpfs mounted on an empty folder, where the
// process may mount (root, or CAP_SYS_ADMIN); elsewhere the injected write failures cover it.
#pragma once
#include <sys/mount.h>
#include <unistd.h>

#include <string>

namespace vc::testing {

/// Mounts a tmpfs of `size` (mount's size= option, e.g. "96k") on the empty folder dir. Not
/// mounted: the folder is removed at once; mounted: unmounted and removed when this goes out
/// of scope (also when a REQUIRE fails), so no mount is left behind.
class SmallTmpfs {
 public:
  SmallTmpfs(const std::string& dir, const std::string& size)
      : dir_(dir),
        mounted_(mount("tmpfs", dir.c_str(), "tmpfs", 0, ("size=" + size).c_str()) == 0) {
    if (!mounted_) rmdir(dir_.c_str());
  }
  ~SmallTmpfs() {
    if (!mounted_) return;
    umount(dir_.c_str());
    rmdir(dir_.c_str());
  }
  SmallTmpfs(const SmallTmpfs&) = delete;
  SmallTmpfs& operator=(const SmallTmpfs&) = delete;
  bool mounted() const { return mounted_; }

 private:
  std::string dir_;
  bool mounted_;
};

}  // namespace vc::testing
