#include "tools/reports/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <vector>

namespace rowfeed::tools {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what, int err) {
  throw WriteError(path + ": cannot write: " + what + (err ? std::string(": ") + std::strerror(err) : ""));
}

mode_t create_mode() {
  const mode_t mask = ::umask(0);  // read the umask: set it and put it back
  ::umask(mask);
  return static_cast<mode_t>(0666 & ~mask);
}

// Every byte of `text` to fd; false with errno set on a failed write.
bool write_all(int fd, const std::string& text) {
  const char* p = text.data();
  std::size_t left = text.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  return true;
}

// A device, pipe or socket (/dev/stdout, a FIFO, /dev/full) is written in place: renaming a
// temporary file over it would replace the device node with a regular file.
void write_in_place(const std::string& path, const std::string& text) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_TRUNC);
  if (fd < 0) fail(path, "open", errno);
  if (!write_all(fd, text)) {
    const int err = errno;
    ::close(fd);
    fail(path, "write", err);
  }
  if (::close(fd) != 0) fail(path, "close", errno);
}

}  // namespace

void write_file_atomic(const std::string& path, const std::string& text) {
  if (path.empty()) throw WriteError("cannot write: empty file name");
  const std::filesystem::path target(path);
  if (std::filesystem::is_directory(target)) fail(path, "it is a folder", 0);
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) return write_in_place(path, text);
  const std::filesystem::path dir = target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  std::string tmpl = (dir / ("." + target.filename().string() + ".tmp.XXXXXX")).string();
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0) fail(path, "cannot create a temporary file in " + dir.string(), errno);
  const std::string tmp(name.data());
  auto abandon = [&](const std::string& what, int err) {
    ::close(fd);
    ::unlink(tmp.c_str());
    fail(path, what, err);
  };
  if (!write_all(fd, text)) abandon("write", errno);
  if (::fchmod(fd, create_mode()) != 0) abandon("chmod", errno);
  if (::fsync(fd) != 0) abandon("fsync", errno);
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    fail(path, "close", err);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    fail(path, "rename", err);
  }
  // The rename itself survives a crash once the folder is synced; a folder that cannot be
  // opened for that (rare) still holds the whole file.
  if (const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY); dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace rowfeed::tools
