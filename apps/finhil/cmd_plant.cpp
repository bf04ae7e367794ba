// `finhil plant simulate` — open-loop run of the plant card against a command CSV (t, u_c), to validate a
// card against logs of a real actuator. Output: the true state, load torque and the sensor readings.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "finhil/plant/fin_actuator.hpp"
#include "finhil/plant/plant_card.hpp"
#include "subcommand.hpp"

namespace {

namespace fp = finhil::plant;

struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream ss(line);
  while (std::getline(ss, cell, ',')) out.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

bool parse_double(const std::string& s, double& v) {
  if (s.empty()) return false;
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(v);
}

struct Row {
  double t, u_c;
};

// Reads "t,u_c" (header required; accepted names: t | t_s and u_c | u_c_V; extra columns ignored).
std::vector<Row> read_input(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the input file");
  std::string line;
  int lineno = 0;
  int col_t = -1, col_u = -1;
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    ++lineno;
    const std::string tl = trim(line);
    if (tl.empty() || tl[0] == '#') continue;
    const auto cells = split(tl);
    if (col_t < 0) {
      for (std::size_t i = 0; i < cells.size(); ++i) {
        if (cells[i] == "t" || cells[i] == "t_s") col_t = static_cast<int>(i);
        if (cells[i] == "u_c" || cells[i] == "u_c_V") col_u = static_cast<int>(i);
      }
      if (col_t < 0 || col_u < 0)
        throw InputError(path + ":" + std::to_string(lineno) +
                         ": the header must name the columns 't' (or 't_s') and 'u_c' (or 'u_c_V'); got '" + tl + "'");
      continue;
    }
    const auto need = static_cast<std::size_t>(std::max(col_t, col_u));
    if (cells.size() <= need)
      throw InputError(path + ":" + std::to_string(lineno) + ": expected at least " + std::to_string(need + 1) +
                       " columns, got " + std::to_string(cells.size()));
    Row r{};
    if (!parse_double(cells[static_cast<std::size_t>(col_t)], r.t))
      throw InputError(path + ":" + std::to_string(lineno) + ": column 't': '" + cells[static_cast<std::size_t>(col_t)] +
                       "' is not a finite number");
    if (!parse_double(cells[static_cast<std::size_t>(col_u)], r.u_c))
      throw InputError(path + ":" + std::to_string(lineno) + ": column 'u_c': '" +
                       cells[static_cast<std::size_t>(col_u)] + "' is not a finite number");
    if (!rows.empty() && !(r.t > rows.back().t))
      throw InputError(path + ":" + std::to_string(lineno) + ": t = " + cells[static_cast<std::size_t>(col_t)] +
                       " does not increase");
    rows.push_back(r);
  }
  if (col_t < 0) throw InputError(path + ": empty input (a header 't,u_c' and at least two rows are required)");
  if (rows.size() < 2) throw InputError(path + ": at least two data rows are required (the run ends at the last t)");
  return rows;
}

std::map<std::string, std::string> parse_sets(const std::vector<std::string>& sets) {
  std::map<std::string, std::string> m;
  for (const auto& s : sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0) throw InputError("--set '" + s + "': expected key=value");
    m[trim(s.substr(0, eq))] = trim(s.substr(eq + 1));
  }
  return m;
}

struct Options {
  std::string plant, input, out;
  std::vector<std::string> sets;
  std::uint64_t seed = 1;
  double out_dt = 0.0;
};

int simulate(const Options& o) {
  std::vector<Row> rows;
  fp::PlantParams p;
  try {
    p = fp::load_plant_card(o.plant);
    fp::apply_overrides(p, parse_sets(o.sets), o.plant + " (--set)");
    rows = read_input(o.input);
  } catch (const std::exception& e) {
    std::cerr << "finhil plant simulate: " << e.what() << "\n";
    return 2;
  }
  if (o.out_dt < 0.0 || !std::isfinite(o.out_dt)) {
    std::cerr << "finhil plant simulate: --out-dt must be > 0\n";
    return 2;
  }
  std::ofstream file;
  std::ostream* os = &std::cout;
  if (o.out != "-") {
    file.open(o.out);
    if (!file) {
      std::cerr << "finhil plant simulate: cannot write '" << o.out << "'\n";
      return 2;
    }
    os = &file;
  }

  const fp::FinActuator plant(p);
  fp::Sensors sensors(p.pot, p.tach, p.gear(), o.seed);
  const fp::Disturbance dist = plant.nominal_disturbance();
  fp::PlantState x = plant.initial_state();
  const double t0 = rows.front().t, t_end = rows.back().t;
  x.t = t0;

  *os << "t_s,theta_m_rad,omega_m_radps,i_a_A,theta_L_rad,omega_L_radps,T_L_Nm,u_c_V,u_V,pot_counts,pot_angle_rad,"
         "pot_fin_angle_rad,tach_counts,tach_omega_m_radps,tach_valid,saturated,at_end_stop\n";
  fp::PotReading pot{};
  fp::TachReading tach{};
  long long k_pot = 0, k_tach = 0, k_out = 0;
  std::size_t row = 0;
  double u_c = rows.front().u_c;
  char buf[512];
  auto emit = [&]() {
    const fp::PlantOutputs out = plant.evaluate(x, u_c, dist);
    std::snprintf(buf, sizeof buf,
                  "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%u,%.17g,%.17g,%d,%.17g,%d,%d,%d\n", x.t,
                  x.theta_m, x.omega_m, x.i_a, x.theta_L, x.omega_L, out.T_L, u_c, out.u, pot.counts, pot.angle,
                  pot.fin_angle, tach.counts, tach.omega_m, tach.valid ? 1 : 0, out.saturated ? 1 : 0,
                  out.at_end_stop ? 1 : 0);
    *os << buf;
  };
  auto t_pot = [&] { return t0 + static_cast<double>(k_pot) / p.pot.rate_hz; };
  auto t_tach = [&] { return t0 + static_cast<double>(k_tach) / p.tach.rate_hz; };
  auto t_out = [&] {
    return o.out_dt > 0.0 ? t0 + static_cast<double>(k_out) * o.out_dt : std::numeric_limits<double>::infinity();
  };
  const double eps = 1e-12 * std::max(1.0, std::fabs(t_end));
  while (true) {
    // Events at the current time: command switch (ZOH), sensor samples, output.
    bool row_event = false;
    while (row < rows.size() && rows[row].t <= x.t + eps) {
      u_c = rows[row].u_c;
      ++row;
      row_event = true;
    }
    if (t_pot() <= x.t + eps) {
      pot = sensors.sample_pot(x);
      while (t_pot() <= x.t + eps) ++k_pot;
    }
    if (t_tach() <= x.t + eps) {
      tach = sensors.sample_tach(x);
      while (t_tach() <= x.t + eps) ++k_tach;
    }
    bool out_event = false;
    while (t_out() <= x.t + eps) {
      ++k_out;
      out_event = true;
    }
    if (o.out_dt > 0.0 ? out_event : row_event) emit();
    if (x.t >= t_end - eps) break;
    const double t_next = std::min({row < rows.size() ? rows[row].t : t_end, t_pot(), t_tach(), t_out(), t_end});
    const double t_target = t_next;
    plant.advance(x, t_target - x.t, u_c, dist);
    x.t = t_target;
  }
  if (file.is_open()) {
    file.close();
    if (!file) {
      std::cerr << "finhil plant simulate: error writing '" << o.out << "'\n";
      return 2;
    }
  }
  return 0;
}

const finhil::cli::Registrar reg{
    "plant", "plant model tools (open-loop simulation of a plant card)", [](CLI::App& app) -> finhil::cli::RunFn {
      app.require_subcommand(1);
      auto opts = std::make_shared<Options>();
      CLI::App* sim = app.add_subcommand(
          "simulate",
          "open loop: read t,u_c (CSV, header required, zero-order hold between rows) and write the true state, "
          "load torque and sensor readings (CSV with units)");
      sim->add_option("--plant", opts->plant, "plant card (YAML)")->required();
      sim->add_option("--input", opts->input, "command CSV with columns t [s], u_c [V]")->required();
      sim->add_option("--out", opts->out, "output CSV ('-' = stdout)")->required();
      sim->add_option("--set", opts->sets, "override a card key, e.g. --set load.U=12 (repeatable)");
      sim->add_option("--seed", opts->seed, "sensor noise seed (same seed → same output, bit for bit)");
      sim->add_option("--out-dt", opts->out_dt,
                      "write rows on a uniform grid of this period [s] instead of at the input rows");
      return [opts, sim]() -> int {
        if (sim->parsed()) return simulate(*opts);
        return 2;
      };
    }};

}  // namespace
