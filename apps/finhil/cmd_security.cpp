// finhil security — the files DDS-Security needs (docs/dds-qos.md "Security"):
//   finhil security init DIR [--force] [--valid-days N]   CA, identities per role, signed governance/permissions
//   finhil security check DIR [--role R]...               verify the chain, the keys and the S/MIME signatures
// Exit codes: 0 ok, 1 check found a bad file, 2 bad input / cannot write.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "finhil/dds/security.hpp"
#include "subcommand.hpp"

namespace {

namespace sec = finhil::dds::security;

struct Opts {
  std::string dir;
  bool force = false;
  int valid_days = 3650;
  std::vector<std::string> roles;
};

int run_init(const Opts& o) {
  sec::InitOptions io;
  io.dir = o.dir;
  io.force = o.force;
  io.valid_days = o.valid_days;
  const std::vector<std::string> files = sec::init(io);
  for (const auto& f : files) std::cout << "wrote " << f << "\n";
  std::cout << "finhil security: " << files.size() << " files in " << o.dir
            << " (roles bench, plant, controller, observer); use: finhil bench run --security " << o.dir << " ...\n";
  return 0;
}

int run_check(const Opts& o) {
  for (const auto& r : o.roles) {
    if (!sec::known_role(r)) {
      std::cerr << "finhil security check: --role '" << r << "': unknown (known: bench, plant, controller, observer)\n";
      return 2;
    }
  }
  int bad = 0;
  const auto items = sec::check(o.dir, o.roles);
  for (const auto& i : items) {
    if (i.ok) {
      std::cout << "ok   " << i.file << ": " << i.detail << "\n";
    } else {
      ++bad;
      std::cout << "FAIL " << i.detail << "\n";
    }
  }
  std::cout << "finhil security check: " << items.size() - static_cast<std::size_t>(bad) << " of " << items.size()
            << " ok\n";
  return bad == 0 ? 0 : 1;
}

const finhil::cli::Registrar reg{
    "security", "DDS-Security files: init (CA, identities, signed governance/permissions), check", [](CLI::App& app) {
      auto o = std::make_shared<Opts>();
      app.require_subcommand(1);
      auto* init = app.add_subcommand("init", "create DIR: a CA, an identity per role, signed governance and permissions");
      init->add_option("dir", o->dir, "directory to create (refused if it exists and is not empty)")->required();
      init->add_flag("--force", o->force, "overwrite the security files of an existing DIR");
      init->add_option("--valid-days", o->valid_days, "validity of the certificates and grants [days]")
          ->check(CLI::Range(1, 36500));
      auto* check = app.add_subcommand("check", "verify DIR: CA, identity chains and keys, S/MIME signatures");
      check->add_option("dir", o->dir, "security directory")->required();
      check->add_option("--role", o->roles, "only these roles (default: every identity in DIR)");
      return [o, init, check]() -> int {
        try {
          if (init->parsed()) return run_init(*o);
          if (check->parsed()) return run_check(*o);
        } catch (const std::exception& e) {
          std::cerr << "finhil security: " << e.what() << "\n";
          return 2;
        }
        return 2;
      };
    }};

}  // namespace
