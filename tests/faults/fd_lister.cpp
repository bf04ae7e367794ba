// Test helper: prints the descriptors this process holds, one number a line, after opening one of its own
// (/dev/null, printed as "own N"). Spawned by the bench's spawn path to show what a node inherits.
#include <dirent.h>
#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>

int main() {
  const int own = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  DIR* d = ::opendir("/proc/self/fd");
  if (d == nullptr) {
    std::perror("/proc/self/fd");
    return 2;
  }
  const int dir_fd = ::dirfd(d);
  while (const dirent* e = ::readdir(d)) {
    if (e->d_name[0] == '.') continue;
    const int fd = std::atoi(e->d_name);
    if (fd == dir_fd) continue;  // the listing's own descriptor
    char target[256] = {};
    char link[64];
    std::snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
    const ssize_t n = ::readlink(link, target, sizeof target - 1);
    std::printf("%s %d %s\n", fd == own ? "own" : "fd", fd, n > 0 ? target : "?");
  }
  ::closedir(d);
  std::fflush(stdout);
  return 0;
}
