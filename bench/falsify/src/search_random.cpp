// random: uniform points in the unit cube (the baseline every other search must beat).
#include "finhil/falsify/search.hpp"

namespace finhil::falsify {
namespace {
class RandomSearch final : public Search {
 public:
  RandomSearch(std::size_t n, std::uint64_t seed) : n_(n), rng_(seed ^ 0x52414E44ull) {}
  std::vector<Point> ask(std::size_t max_n) override {
    std::vector<Point> out;
    const std::size_t batch = max_n < 8 ? max_n : 8;
    for (std::size_t b = 0; b < batch; ++b) {
      Point p(n_);
      for (auto& v : p) v = rng_.uniform();
      out.push_back(std::move(p));
    }
    return out;
  }
  void tell(const std::vector<Point>&, const std::vector<double>&) override {}
  std::string name() const override { return "random"; }

 private:
  std::size_t n_;
  Rng rng_;
};
}  // namespace

std::unique_ptr<Search> make_random_search(std::size_t dim, std::uint64_t seed) {
  return std::make_unique<RandomSearch>(dim, seed);
}
}  // namespace finhil::falsify
