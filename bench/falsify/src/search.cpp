#include "finhil/falsify/search.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace finhil::falsify {

double Rng::normal() noexcept {
  double u1 = uniform();
  while (u1 <= 0.0) u1 = uniform();
  const double u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

const std::vector<std::string>& search_names() {
  static const std::vector<std::string> n{"vertices", "random", "cmaes"};
  return n;
}

std::unique_ptr<Search> make_search(const std::string& name, std::size_t dim, std::uint64_t seed) {
  if (dim == 0) throw std::invalid_argument("search: the search space has no dimension");
  if (name == "vertices") return make_vertices_search(dim, seed);
  if (name == "random") return make_random_search(dim, seed);
  if (name == "cmaes") return make_cmaes_search(dim, seed);
  throw std::invalid_argument("--search: got '" + name + "', expected one of vertices, random, cmaes" +
                              (name.rfind("nlopt", 0) == 0 ? " (nlopt:ALG is not built: libnlopt is not a dependency yet)" : ""));
}

}  // namespace finhil::falsify
