#pragma once
// finhil::falsify — search algorithms behind one ask/tell interface. Pure: no I/O; no threads except
// nlopt:ALG's optimiser thread (NLopt drives its objective by callback).
// Every algorithm works on the unit cube [0, 1]^n (the driver maps it onto the search box); it is seeded and
// deterministic: the same seed and the same told values give the same points, whatever evaluates them.
// Adding an algorithm is one file (search_<name>.cpp) and one line in make_search().
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace finhil::falsify {

using Point = std::vector<double>;

class Search {
 public:
  virtual ~Search() = default;
  /// The next batch of points to evaluate (at most max_n, at least 1 while max_n ≥ 1), each in [0, 1]^n.
  [[nodiscard]] virtual std::vector<Point> ask(std::size_t max_n) = 0;
  /// The values (robustness: smaller is worse for the controller) of the points of the last ask, in order.
  virtual void tell(const std::vector<Point>& x, const std::vector<double>& f) = 0;
  [[nodiscard]] virtual std::string name() const = 0;
};

/// vertices | random | cmaes | nlopt:ALG. Throws std::invalid_argument naming the value and the valid names for
/// an unknown name.
[[nodiscard]] std::unique_ptr<Search> make_search(const std::string& name, std::size_t dim, std::uint64_t seed);
/// Every valid name: vertices, random, cmaes, then nlopt:ALG for each ALG of nlopt_algorithm_names().
[[nodiscard]] const std::vector<std::string>& search_names();
/// "one of vertices, random, cmaes, nlopt:GN_DIRECT, …" (for error messages).
[[nodiscard]] std::string search_names_text();
/// The NLopt algorithms `nlopt:ALG` accepts (derivative-free, bounds only): GN_DIRECT, GN_DIRECT_L, …, LN_BOBYQA, ….
[[nodiscard]] const std::vector<std::string>& nlopt_algorithm_names();

// One factory per algorithm (one file each).
[[nodiscard]] std::unique_ptr<Search> make_vertices_search(std::size_t dim, std::uint64_t seed);
[[nodiscard]] std::unique_ptr<Search> make_random_search(std::size_t dim, std::uint64_t seed);
[[nodiscard]] std::unique_ptr<Search> make_cmaes_search(std::size_t dim, std::uint64_t seed);
/// `alg` without the "nlopt:" prefix. The optimiser runs in a thread of its own (NLopt calls the objective back):
/// one point per ask, so -j does not parallelise it.
[[nodiscard]] std::unique_ptr<Search> make_nlopt_search(const std::string& alg, std::size_t dim, std::uint64_t seed);

/// SplitMix64 stream: uniform in [0, 1) with 53 bits, standard normal (Box–Muller). Same numbers everywhere.
struct Rng {
  std::uint64_t s;
  explicit Rng(std::uint64_t seed) : s(seed) {}
  std::uint64_t next() noexcept {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() noexcept { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double normal() noexcept;
};

}  // namespace finhil::falsify
