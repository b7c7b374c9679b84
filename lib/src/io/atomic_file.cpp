#include <circlecal/atomic_file.hpp>

#include <circlecal/error.hpp>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace circlecal {

void write_file_atomically(const std::string& path, const std::string& contents) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::string tmpl = (dir / ("." + target.filename().string() + ".tmp.XXXXXX")).string();
  const int fd = ::mkstemp(tmpl.data());
  if (fd < 0) throw Error("cannot write '" + path + "': " + std::strerror(errno));
  auto cleanup_fail = [&](const char* what) {
    const std::string reason = std::strerror(errno);
    ::close(fd);
    ::unlink(tmpl.c_str());
    throw Error("cannot write '" + path + "': " + what + ": " + reason);
  };
  std::size_t done = 0;
  while (done < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      cleanup_fail("write failed");
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) cleanup_fail("flush failed");
  ::fchmod(fd, 0644);
  if (::close(fd) != 0) {
    const std::string reason = std::strerror(errno);
    ::unlink(tmpl.c_str());
    throw Error("cannot write '" + path + "': close failed: " + reason);
  }
  if (std::rename(tmpl.c_str(), path.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    ::unlink(tmpl.c_str());
    throw Error("cannot write '" + path + "': rename failed: " + reason);
  }
}

}  // namespace circlecal

namespace circlecal {

namespace {

std::string hidden_sibling(const std::string& target, const char* tag) {
  namespace fs = std::filesystem;
  const fs::path t(target);
  const fs::path dir = t.has_parent_path() ? t.parent_path() : fs::path(".");
  return (dir / ("." + t.filename().string() + "." + tag + ".XXXXXX")).string();
}

void sync_directory_of(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  const std::string dir = p.has_parent_path() ? p.parent_path().string() : std::string(".");
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

// A copy of the existing `target` under a fresh hidden name (a hard link where the file
// system allows it); empty when the target does not exist.
std::string keep_previous(const std::string& target) {
  struct stat st {};
  if (::lstat(target.c_str(), &st) != 0) {
    if (errno == ENOENT) return {};
    throw Error("cannot replace '" + target + "': " + std::strerror(errno));
  }
  if (S_ISDIR(st.st_mode)) return {};  // nothing to keep: the rename fails and says why
  std::string name = hidden_sibling(target, "previous");
  const int fd = ::mkstemp(name.data());
  if (fd < 0) throw Error("cannot replace '" + target + "': " + std::strerror(errno));
  ::close(fd);
  ::unlink(name.c_str());
  if (::link(target.c_str(), name.c_str()) == 0) return name;
  std::error_code ec;
  std::filesystem::copy_file(target, name, ec);
  if (ec) {
    ::unlink(name.c_str());
    throw Error("cannot replace '" + target + "': cannot keep its previous contents: " + ec.message());
  }
  return name;
}

}  // namespace

std::string make_staging_path(const std::string& target) {
  std::string name = hidden_sibling(target, "staged");
  const int fd = ::mkstemp(name.data());
  if (fd < 0) throw Error("cannot write '" + target + "': " + std::strerror(errno));
  ::close(fd);
  return name;
}

void discard_staged_files(const std::vector<StagedFile>& files) noexcept {
  for (const StagedFile& f : files) ::unlink(f.staged.c_str());
}

void commit_staged_files(const std::vector<StagedFile>& files) {
  std::vector<std::string> previous(files.size());
  auto drop_previous = [&] {
    for (const std::string& p : previous)
      if (!p.empty()) ::unlink(p.c_str());
  };
  try {
    for (std::size_t i = 0; i < files.size(); ++i) previous[i] = keep_previous(files[i].target);
  } catch (const Error&) {
    drop_previous();
    discard_staged_files(files);
    throw;
  }
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (std::rename(files[i].staged.c_str(), files[i].target.c_str()) == 0) continue;
    const std::string reason = std::strerror(errno);
    for (std::size_t k = 0; k < i; ++k) {  // undo
      if (previous[k].empty()) {
        ::unlink(files[k].target.c_str());
      } else if (std::rename(previous[k].c_str(), files[k].target.c_str()) == 0) {
        previous[k].clear();
      }
    }
    drop_previous();
    discard_staged_files(files);
    throw Error("cannot write '" + files[i].target + "': rename failed: " + reason);
  }
  drop_previous();
  if (!files.empty()) sync_directory_of(files.front().target);
}

}  // namespace circlecal
