// vertices: every corner of the box first (binary order; for n > 12 dimensions a random subset), then random
// vertex sequences (each coordinate — a card parameter or a control point of a signal — at one of its bounds).
// For a bounded disturbance the worst case is often a vertex.
#include "finhil/falsify/search.hpp"

namespace finhil::falsify {
namespace {
class VerticesSearch final : public Search {
 public:
  VerticesSearch(std::size_t n, std::uint64_t seed) : n_(n), rng_(seed ^ 0x56455254ull) {}
  std::vector<Point> ask(std::size_t max_n) override {
    std::vector<Point> out;
    const std::size_t batch = max_n < 8 ? max_n : 8;
    const bool enumerate = n_ <= 12;
    const std::uint64_t corners = enumerate ? (std::uint64_t{1} << n_) : 0;
    for (std::size_t b = 0; b < batch; ++b) {
      Point p(n_);
      if (next_ < corners) {
        for (std::size_t i = 0; i < n_; ++i) p[i] = ((next_ >> i) & 1u) ? 1.0 : 0.0;
        ++next_;
      } else {
        for (auto& v : p) v = (rng_.next() >> 63) ? 1.0 : 0.0;
      }
      out.push_back(std::move(p));
    }
    return out;
  }
  void tell(const std::vector<Point>&, const std::vector<double>&) override {}
  std::string name() const override { return "vertices"; }

 private:
  std::size_t n_;
  Rng rng_;
  std::uint64_t next_ = 0;
};
}  // namespace

std::unique_ptr<Search> make_vertices_search(std::size_t dim, std::uint64_t seed) {
  return std::make_unique<VerticesSearch>(dim, seed);
}
}  // namespace finhil::falsify
