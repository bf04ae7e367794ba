// A node spawned by the bench holds only 0, 1, 2 and what it opened itself: descriptors the bench has open
// without O_CLOEXEC (as Fast DDS's sockets and /dev/shm segments are) do not leak into it, and are marked
// close-on-exec for any other exec of the bench.
#include <fcntl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <set>
#include <utility>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "finhil/bench/node_process.hpp"

namespace {

struct Listing {
  std::set<int> inherited;  // every descriptor but the helper's own
  int own = -1;
  std::string text;
};

Listing spawn_and_list() {
  finhil::bench::SpawnSpec spec;
  spec.name = "fd_lister";
  spec.exe = FINHIL_FD_LISTER;
  finhil::bench::NodeProcess p(std::move(spec));
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (p.running() && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_FALSE(p.running()) << "the helper did not exit";
  EXPECT_EQ(p.exit_code(), 0) << p.exit_description();
  Listing l;
  l.text = p.take_log();
  std::istringstream in(l.text);
  std::string kind, target;
  int fd = -1;
  while (in >> kind >> fd >> target) {
    if (kind == "own") l.own = fd;
    else l.inherited.insert(fd);
  }
  return l;
}

}  // namespace

TEST(SpawnFds, NodeInheritsOnlyStdio) {
  // Descriptors as a library would open them: no O_CLOEXEC / SOCK_CLOEXEC.
  const int file = ::open("/dev/null", O_RDONLY);
  const int sock = ::socket(AF_INET, SOCK_DGRAM, 0);
  int pipe_fds[2];
  ASSERT_EQ(::pipe(pipe_fds), 0);
  ASSERT_GE(file, 3);
  ASSERT_GE(sock, 3);
  const Listing l = spawn_and_list();
  // The spawn also marks the bench's own descriptors close-on-exec (for every other exec of the bench).
  for (const int fd : {file, sock, pipe_fds[0], pipe_fds[1]})
    EXPECT_NE(::fcntl(fd, F_GETFD) & FD_CLOEXEC, 0) << "fd " << fd << " is not FD_CLOEXEC after a spawn";
  ::close(file);
  ::close(sock);
  ::close(pipe_fds[0]);
  ::close(pipe_fds[1]);
  EXPECT_GE(l.own, 3) << "the helper's own descriptor is listed (the listing works):\n" << l.text;
  EXPECT_EQ(l.inherited, (std::set<int>{0, 1, 2})) << l.text;
}
