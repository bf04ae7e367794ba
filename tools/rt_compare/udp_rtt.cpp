// finhil_udp_rtt — the raw UDP multicast round trip on 127.0.0.1 between two processes: the floor under a
// lockstep tick (one frame each way through the same loopback multicast path as the udp CAN bus). The process
// forks: the child echoes every datagram from group:port_a to group:port_b, the parent sends and waits.
// Both sockets: IP_MULTICAST_IF 127.0.0.1, TTL 1, joined on 127.0.0.1. Prints one JSON object (µs).
//   finhil_udp_rtt [--group 239.74.163.3] [--port 45863] [--count 20000] [--warmup 1000]
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

[[noreturn]] void fail(const std::string& what) {
  std::fprintf(stderr, "finhil_udp_rtt: %s: %s\n", what.c_str(), std::strerror(errno));
  std::exit(1);
}

// A socket bound to group:port, joined on 127.0.0.1, sending to the group through 127.0.0.1 with TTL 1.
int group_socket(const in_addr& group, std::uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) fail("socket");
  const int one = 1;
  if (::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0) fail("SO_REUSEADDR");
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr = group;
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) fail("bind port " + std::to_string(port));
  in_addr lo{};
  lo.s_addr = htonl(INADDR_LOOPBACK);
  ip_mreq m{};
  m.imr_multiaddr = group;
  m.imr_interface = lo;
  if (::setsockopt(fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &m, sizeof m) != 0) fail("IP_ADD_MEMBERSHIP on 127.0.0.1");
  if (::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_IF, &lo, sizeof lo) != 0) fail("IP_MULTICAST_IF 127.0.0.1");
  const unsigned char ttl = 1, loop = 1;
  if (::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl) != 0) fail("IP_MULTICAST_TTL");
  if (::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop) != 0) fail("IP_MULTICAST_LOOP");
  return fd;
}

sockaddr_in to(const in_addr& group, std::uint16_t port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr = group;
  return a;
}

// Receive the next datagram whose first byte is `tag` (own loopback copies carry the other tag).
void recv_tagged(int fd, char tag, std::uint64_t& seq) {
  char buf[64];
  for (;;) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail("recv");
    if (n >= 9 && buf[0] == tag) {
      std::memcpy(&seq, buf + 1, 8);
      return;
    }
  }
}

void send_tagged(int fd, const sockaddr_in& dst, char tag, std::uint64_t seq) {
  char buf[16] = {};
  buf[0] = tag;
  std::memcpy(buf + 1, &seq, 8);
  if (::sendto(fd, buf, sizeof buf, 0, reinterpret_cast<const sockaddr*>(&dst), sizeof dst) < 0) fail("sendto");
}

double pct(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::max(0.0, q * static_cast<double>(v.size()) - 1e-9));
  return v[std::min(i, v.size() - 1)];
}

}  // namespace

int main(int argc, char** argv) {
  std::string group_s = "239.74.163.3";
  int port = 45863, count = 20000, warmup = 1000;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--group") group_s = v;
    else if (k == "--port") port = std::atoi(v.c_str());
    else if (k == "--count") count = std::atoi(v.c_str());
    else if (k == "--warmup") warmup = std::atoi(v.c_str());
    else {
      std::fprintf(stderr, "finhil_udp_rtt: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  in_addr group{};
  if (::inet_pton(AF_INET, group_s.c_str(), &group) != 1 || port < 1 || port > 65534 || count < 1 || warmup < 0) {
    std::fprintf(stderr, "finhil_udp_rtt: bad --group/--port/--count/--warmup\n");
    return 2;
  }
  const auto pa = static_cast<std::uint16_t>(port), pb = static_cast<std::uint16_t>(port + 1);
  const int total = warmup + count;
  // Both sockets exist before the fork: no datagram is sent before the peer listens.
  const int srv_rx = group_socket(group, pa), cli_rx = group_socket(group, pb);
  const pid_t child = ::fork();
  if (child < 0) fail("fork");
  if (child == 0) {  // echo: 'q' on port A -> 'r' on port B
    ::close(cli_rx);
    const sockaddr_in dst = to(group, pb);
    for (int i = 0; i < total; ++i) {
      std::uint64_t seq = 0;
      recv_tagged(srv_rx, 'q', seq);
      send_tagged(srv_rx, dst, 'r', seq);
    }
    std::_Exit(0);
  }
  ::close(srv_rx);
  const sockaddr_in dst = to(group, pa);
  std::vector<double> rtt_us;
  rtt_us.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < total; ++i) {
    const std::int64_t t0 = now_ns();
    send_tagged(cli_rx, dst, 'q', static_cast<std::uint64_t>(i));
    std::uint64_t seq = 0;
    do recv_tagged(cli_rx, 'r', seq);
    while (seq != static_cast<std::uint64_t>(i));
    if (i >= warmup) rtt_us.push_back(static_cast<double>(now_ns() - t0) * 1e-3);
  }
  int st = 0;
  ::waitpid(child, &st, 0);
  double sum = 0.0;
  for (double v : rtt_us) sum += v;
  std::printf("{\"group\": \"%s\", \"ports\": [%d, %d], \"round_trips\": %zu, \"mean_us\": %.2f, \"p50_us\": %.2f, "
              "\"p90_us\": %.2f, \"p99_us\": %.2f, \"max_us\": %.2f}\n",
              group_s.c_str(), port, port + 1, rtt_us.size(), sum / static_cast<double>(rtt_us.size()),
              pct(rtt_us, 0.5), pct(rtt_us, 0.9), pct(rtt_us, 0.99), pct(rtt_us, 1.0));
  return 0;
}
