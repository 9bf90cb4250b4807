#include "output_guard.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include "error.hpp"
#include "signals.hpp"

namespace vc {

namespace {

std::string folder_of(const std::string& p) {
  const auto k = p.find_last_of('/');
  if (k == std::string::npos) return ".";
  return k == 0 ? "/" : p.substr(0, k);
}

// "pid 1234: simulate run --scene ..." of this process (the lock file's content).
std::string holder_text() {
  std::string cmd;
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  for (char c; in.get(c);) cmd += c ? c : ' ';
  while (!cmd.empty() && cmd.back() == ' ') cmd.pop_back();
  if (cmd.size() > 300) cmd = cmd.substr(0, 300) + " ...";
  return "pid " + std::to_string(::getpid()) + (cmd.empty() ? "" : ": " + cmd);
}

std::string read_holder(int fd) {
  char buf[512];
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  std::string s(buf, n > 0 ? static_cast<size_t>(n) : 0);
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  for (char& c : s)
    if (c == '\n') c = ' ';
  return s.empty() ? "unknown pid" : s;
}

[[noreturn]] void cannot_write(const std::string& path, const std::string& why) {
  throw Error(path + ": cannot write this output: " + why);
}

}  // namespace

OutputClaim::OutputClaim(std::initializer_list<std::string> paths) {
  try {
    for (const auto& p : paths) add(p);
  } catch (...) {
    release();  // a constructor that throws runs no destructor
    throw;
  }
}

OutputClaim::~OutputClaim() { release(); }

void OutputClaim::add(const std::string& path) {
  if (path.empty()) return;
  for (const auto& h : held_)
    if (h.path == path) throw Error(path + ": named as two different outputs");
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) cannot_write(path, "it is a folder");
  const std::string dir = folder_of(path);
  if (::stat(dir.c_str(), &st) != 0)
    cannot_write(path, "folder " + dir + ": " + std::strerror(errno));
  if (!S_ISDIR(st.st_mode)) cannot_write(path, dir + " is not a folder");

  // the lock: retried when the file we locked was removed or replaced by its last holder
  const std::string lock = lock_path(path);
  int fd = -1;
  for (int attempt = 0; attempt < 20; ++attempt) {
    fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) cannot_write(path, "cannot create " + lock + ": " + std::strerror(errno));
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      const std::string who = err == EWOULDBLOCK ? read_holder(fd) : std::string();
      ::close(fd);
      if (err == EWOULDBLOCK)
        throw Error(path + ": another process is writing this output (" + who + ", lock " + lock +
                    "); wait for it to end or stop it");
      cannot_write(path, "cannot lock " + lock + ": " + std::strerror(err));
    }
    struct stat a, b;
    if (::fstat(fd, &a) == 0 && ::stat(lock.c_str(), &b) == 0 && a.st_ino == b.st_ino &&
        a.st_dev == b.st_dev)
      break;
    ::close(fd);
    fd = -1;
  }
  if (fd < 0) cannot_write(path, "cannot take the lock " + lock);
  const std::string me = holder_text() + "\n";
  if (::ftruncate(fd, 0) != 0 ||
      ::pwrite(fd, me.data(), me.size(), 0) != static_cast<ssize_t>(me.size())) {
    const int err = errno;
    ::unlink(lock.c_str());
    ::close(fd);
    cannot_write(path, "cannot write " + lock + ": " + std::strerror(err));
  }
  held_.push_back({path, lock, fd});
  signals::track(lock);

  // the folder accepts the temporary file the output is written as
  const std::string tmp = path + ".tmp";
  const int t = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (t < 0) {
    const int err = errno;
    release();
    cannot_write(path, "cannot create " + tmp + ": " + std::strerror(err));
  }
  ::close(t);
  ::unlink(tmp.c_str());
}

void OutputClaim::release() {
  for (auto it = held_.rbegin(); it != held_.rend(); ++it) {
    ::unlink(it->lock.c_str());  // before the unlock: a waiter then re-opens a fresh file
    signals::untrack(it->lock);
    ::close(it->fd);
  }
  held_.clear();
}

}  // namespace vc
