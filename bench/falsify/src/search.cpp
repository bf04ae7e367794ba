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
  static const std::vector<std::string> n = [] {
    std::vector<std::string> v{"vertices", "random", "cmaes"};
    for (const auto& a : nlopt_algorithm_names()) v.push_back("nlopt:" + a);
    return v;
  }();
  return n;
}

std::string search_names_text() {
  std::string t = "one of";
  for (const auto& n : search_names()) t += (t.size() > 6 ? ", " : " ") + n;
  return t;
}

std::unique_ptr<Search> make_search(const std::string& name, std::size_t dim, std::uint64_t seed) {
  if (dim == 0) throw std::invalid_argument("search: the search space has no dimension");
  if (name == "vertices") return make_vertices_search(dim, seed);
  if (name == "random") return make_random_search(dim, seed);
  if (name == "cmaes") return make_cmaes_search(dim, seed);
  if (name.rfind("nlopt:", 0) == 0) return make_nlopt_search(name.substr(6), dim, seed);
  throw std::invalid_argument("--search: got '" + name + "', expected " + search_names_text());
}

}  // namespace finhil::falsify
