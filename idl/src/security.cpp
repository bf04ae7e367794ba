// finhil::dds::security — CA, identities and signed governance/permissions for DDS-Security (OpenSSL 3's
// libcrypto), and their verification.
#include <finhil/dds/security.hpp>
#include <finhil/dds/topics.hpp>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <openssl/bio.h>
#include <openssl/bn.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

namespace fs = std::filesystem;

namespace finhil::dds::security {
namespace {

template <class T, void (*F)(T*)>
struct Free {
  void operator()(T* p) const { F(p); }
};
using Bio = std::unique_ptr<BIO, Free<BIO, BIO_free_all>>;
using Key = std::unique_ptr<EVP_PKEY, Free<EVP_PKEY, EVP_PKEY_free>>;
using Cert = std::unique_ptr<X509, Free<X509, X509_free>>;
using Store = std::unique_ptr<X509_STORE, Free<X509_STORE, X509_STORE_free>>;
using StoreCtx = std::unique_ptr<X509_STORE_CTX, Free<X509_STORE_CTX, X509_STORE_CTX_free>>;
using Pkcs7 = std::unique_ptr<PKCS7, Free<PKCS7, PKCS7_free>>;
using Bn = std::unique_ptr<BIGNUM, Free<BIGNUM, BN_free>>;

// The newest OpenSSL error as text ("" when there is none); clears the queue.
std::string ssl_error() {
  const unsigned long e = ERR_get_error();
  ERR_clear_error();
  if (e == 0) return "";
  char buf[256];
  ERR_error_string_n(e, buf, sizeof buf);
  return buf;
}

[[noreturn]] void fail(const std::string& file, const std::string& why) {
  const std::string ssl = ssl_error();
  throw SecurityError(file + ": " + why + (ssl.empty() ? "" : " (" + ssl + ")"));
}

std::string subject_of(std::string_view role) { return "CN=finhil-" + std::string(role); }

// ---------------------------------------------------------------- files
std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SecurityError(path + ": cannot read (" + std::strerror(errno) + ")");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Writes `text` to a new temporary file in the same directory (O_EXCL, O_NOFOLLOW, `mode`), then renames it
// over `path`.
void write_file(const std::string& path, const std::string& text, mode_t mode) {
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, mode);
  if (fd < 0) throw SecurityError(tmp + ": cannot create (" + std::strerror(errno) + ")");
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      throw SecurityError(path + ": write failed (" + std::strerror(err) + ")");
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fchmod(fd, mode) != 0 || ::fsync(fd) != 0 || ::close(fd) != 0 || ::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw SecurityError(path + ": cannot write (" + std::strerror(err) + ")");
  }
}

std::string bio_text(BIO* b) {
  char* data = nullptr;
  const long n = BIO_get_mem_data(b, &data);
  return n > 0 ? std::string(data, static_cast<std::size_t>(n)) : std::string();
}

Bio mem_bio() { return Bio(BIO_new(BIO_s_mem())); }
Bio mem_bio(const std::string& text) { return Bio(BIO_new_mem_buf(text.data(), static_cast<int>(text.size()))); }

Cert load_cert(const std::string& path) {
  const std::string text = read_file(path);
  Bio b = mem_bio(text);
  Cert c(PEM_read_bio_X509(b.get(), nullptr, nullptr, nullptr));
  if (!c) fail(path, "not a PEM certificate");
  return c;
}

Key load_key(const std::string& path) {
  const std::string text = read_file(path);
  Bio b = mem_bio(text);
  Key k(PEM_read_bio_PrivateKey(b.get(), nullptr, nullptr, nullptr));
  if (!k) fail(path, "not a PEM private key (unencrypted)");
  return k;
}

std::string cert_pem(X509* c) {
  Bio b = mem_bio();
  PEM_write_bio_X509(b.get(), c);
  return bio_text(b.get());
}

std::string key_pem(EVP_PKEY* k) {
  Bio b = mem_bio();
  PEM_write_bio_PrivateKey(b.get(), k, nullptr, nullptr, 0, nullptr, nullptr);
  return bio_text(b.get());
}

// ---------------------------------------------------------------- making
Key make_key(const std::string& for_file) {
  Key k(EVP_EC_gen("P-256"));
  if (!k) fail(for_file, "ECDSA P-256 key generation failed");
  return k;
}

void add_ext(X509* cert, X509* issuer, int nid, const char* value, const std::string& for_file) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value);
  if (ext == nullptr || X509_add_ext(cert, ext, -1) != 1) fail(for_file, std::string("cannot add extension ") + value);
  X509_EXTENSION_free(ext);
}

// A certificate for `subject`'s key signed by `issuer_key` (issuer == nullptr: self-signed CA).
Cert make_cert(EVP_PKEY* key, std::string_view cn, X509* issuer, EVP_PKEY* issuer_key, int days,
               const std::string& for_file) {
  Cert c(X509_new());
  Bn serial(BN_new());
  if (!c || !serial || X509_set_version(c.get(), 2) != 1 || BN_rand(serial.get(), 63, BN_RAND_TOP_ANY, BN_RAND_BOTTOM_ANY) != 1 ||
      BN_to_ASN1_INTEGER(serial.get(), X509_get_serialNumber(c.get())) == nullptr) {
    fail(for_file, "cannot make a certificate");
  }
  X509_gmtime_adj(X509_getm_notBefore(c.get()), -3600);  // an hour of clock skew between hosts
  X509_time_adj_ex(X509_getm_notAfter(c.get()), days, 0, nullptr);
  X509_set_pubkey(c.get(), key);
  X509_NAME* name = X509_get_subject_name(c.get());
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC, reinterpret_cast<const unsigned char*>(cn.data()),
                             static_cast<int>(cn.size()), -1, 0);
  X509_set_issuer_name(c.get(), issuer != nullptr ? X509_get_subject_name(issuer) : name);
  X509* iss = issuer != nullptr ? issuer : c.get();
  if (issuer == nullptr) {
    add_ext(c.get(), iss, NID_basic_constraints, "critical,CA:TRUE", for_file);
    // digitalSignature: the CA itself signs the governance and permissions documents (S/MIME)
    add_ext(c.get(), iss, NID_key_usage, "critical,keyCertSign,cRLSign,digitalSignature", for_file);
  } else {
    add_ext(c.get(), iss, NID_basic_constraints, "critical,CA:FALSE", for_file);
    add_ext(c.get(), iss, NID_key_usage, "critical,digitalSignature,keyAgreement", for_file);
  }
  add_ext(c.get(), iss, NID_subject_key_identifier, "hash", for_file);
  if (X509_sign(c.get(), issuer_key, EVP_sha256()) == 0) fail(for_file, "cannot sign the certificate");
  return c;
}

// S/MIME (multipart/signed, text/plain, detached) as `openssl smime -sign -text` writes it.
std::string smime_sign(const std::string& text, X509* ca, EVP_PKEY* ca_key, const std::string& for_file) {
  Bio in = mem_bio(text);
  Pkcs7 p7(PKCS7_sign(ca, ca_key, nullptr, in.get(), PKCS7_DETACHED | PKCS7_TEXT));
  if (!p7) fail(for_file, "S/MIME signing failed");
  Bio data = mem_bio(text);
  Bio out = mem_bio();
  if (SMIME_write_PKCS7(out.get(), p7.get(), data.get(), PKCS7_DETACHED | PKCS7_TEXT) != 1)
    fail(for_file, "cannot write the S/MIME document");
  return bio_text(out.get());
}

std::string iso_utc(std::time_t t) {
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

// ---------------------------------------------------------------- checking
// The signed content of an S/MIME document verified against `ca`; throws naming `path`.
std::string smime_verify(const std::string& path, X509* ca, const std::string& ca_file) {
  const std::string text = read_file(path);
  Bio b = mem_bio(text);
  BIO* content = nullptr;
  Pkcs7 p7(SMIME_read_PKCS7(b.get(), &content));
  Bio content_owner(content);
  if (!p7) fail(path, "not an S/MIME signed document");
  Store store(X509_STORE_new());
  X509_STORE_add_cert(store.get(), ca);
  Bio out = mem_bio();
  if (PKCS7_verify(p7.get(), nullptr, store.get(), content, out.get(), PKCS7_TEXT) != 1) {
    fail(path, "the S/MIME signature does not verify against " + ca_file + " (tampered, or signed by another CA)");
  }
  return bio_text(out.get());
}

std::string verify_chain(X509* cert, X509* ca) {
  Store store(X509_STORE_new());
  StoreCtx ctx(X509_STORE_CTX_new());
  X509_STORE_add_cert(store.get(), ca);
  if (!ctx || X509_STORE_CTX_init(ctx.get(), store.get(), cert, nullptr) != 1) return "cannot set up verification";
  if (X509_verify_cert(ctx.get()) == 1) return "";
  return X509_verify_cert_error_string(X509_STORE_CTX_get_error(ctx.get()));
}

std::string name_text(X509_NAME* n) {
  Bio b = mem_bio();
  X509_NAME_print_ex(b.get(), n, 0, XN_FLAG_RFC2253);
  return bio_text(b.get());
}

CheckItem item(const std::string& file, const std::string& ok_detail, const std::function<void()>& body) {
  try {
    body();
    return {file, true, ok_detail};
  } catch (const std::exception& e) {
    return {file, false, e.what()};
  }
}

std::string join_topics(const std::vector<std::string>& topics, const char* indent) {
  std::string s;
  for (const auto& t : topics) s += std::string(indent) + "<topic>" + t + "</topic>\n";
  return s;
}

}  // namespace

std::string ca_cert_path(const std::string& dir) { return (fs::path(dir) / "ca.cert.pem").string(); }
std::string ca_key_path(const std::string& dir) { return (fs::path(dir) / "ca.key.pem").string(); }
std::string cert_path(const std::string& dir, std::string_view role) {
  return (fs::path(dir) / (std::string(role) + ".cert.pem")).string();
}
std::string key_path(const std::string& dir, std::string_view role) {
  return (fs::path(dir) / (std::string(role) + ".key.pem")).string();
}
std::string governance_path(const std::string& dir, bool signed_doc) {
  return (fs::path(dir) / (signed_doc ? "governance.p7s" : "governance.xml")).string();
}
std::string permissions_path(const std::string& dir, std::string_view role, bool signed_doc) {
  return (fs::path(dir) / (std::string(role) + (signed_doc ? ".permissions.p7s" : ".permissions.xml"))).string();
}

bool known_role(std::string_view role) {
  return std::find(std::begin(kRoles), std::end(kRoles), role) != std::end(kRoles);
}

std::vector<std::string> publish_topics(std::string_view role) {
  const auto s = [](std::string_view v) { return std::string(v); };
  if (role == "bench") return {s(kTopicPlan), s(kTopicRunControl), s(kTopicLoadCommand)};
  if (role == "plant") return {s(kTopicStatus), s(kTopicResult), s(kTopicTruth)};
  if (role == "controller") return {s(kTopicStatus), s(kTopicResult), s(kTopicTelemetry), s(kTopicDesign)};
  return {};  // observer (and anything else): publishes nothing
}

std::vector<std::string> subscribe_topics(std::string_view role) {
  const auto s = [](std::string_view v) { return std::string(v); };
  if (role == "bench") return {s(kTopicTruth), s(kTopicTelemetry), s(kTopicDesign), s(kTopicStatus), s(kTopicResult)};
  if (role == "plant") return {s(kTopicPlan), s(kTopicRunControl), s(kTopicLoadCommand)};
  if (role == "controller") return {s(kTopicPlan), s(kTopicRunControl)};
  if (role == "observer") return {std::begin(kAllTopics), std::end(kAllTopics)};
  return {};
}

std::string governance_xml(int domain_min, int domain_max) {
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
       "<!-- finhil DDS-Security governance (docs/dds-qos.md \"Security\"): only participants with an identity\n"
       "     from this CA join; discovery, liveliness, metadata and data of every topic are encrypted. -->\n"
       "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\"\n"
       "     xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd\">\n"
       "  <domain_access_rules>\n"
       "    <domain_rule>\n"
       "      <domains><id_range><min>"
    << domain_min << "</min><max>" << domain_max
    << "</max></id_range></domains>\n"
       "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
       "      <enable_join_access_control>true</enable_join_access_control>\n"
       "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
       "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
       "      <rtps_protection_kind>NONE</rtps_protection_kind>\n"
       "      <topic_access_rules>\n"
       "        <topic_rule>\n"
       "          <topic_expression>*</topic_expression>\n"
       "          <enable_discovery_protection>true</enable_discovery_protection>\n"
       "          <enable_liveliness_protection>true</enable_liveliness_protection>\n"
       "          <enable_read_access_control>true</enable_read_access_control>\n"
       "          <enable_write_access_control>true</enable_write_access_control>\n"
       "          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>\n"
       "          <data_protection_kind>ENCRYPT</data_protection_kind>\n"
       "        </topic_rule>\n"
       "      </topic_access_rules>\n"
       "    </domain_rule>\n"
       "  </domain_access_rules>\n"
       "</dds>\n";
  return x.str();
}

std::string permissions_xml(std::string_view role, const std::string& not_before, const std::string& not_after,
                            int domain_min, int domain_max) {
  const auto pub = publish_topics(role);
  const auto sub = subscribe_topics(role);
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
       "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\"\n"
       "     xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd\">\n"
       "  <permissions>\n"
       "    <grant name=\"finhil-"
    << role << "\">\n      <subject_name>" << subject_of(role) << "</subject_name>\n"
    << "      <validity><not_before>" << not_before << "</not_before><not_after>" << not_after
    << "</not_after></validity>\n"
       "      <allow_rule>\n"
       "        <domains><id_range><min>"
    << domain_min << "</min><max>" << domain_max << "</max></id_range></domains>\n";
  // every partition: the bench names one per run group (BASE-<pid>, BASE-probe-<pid>)
  if (!pub.empty()) {
    x << "        <publish>\n          <topics>\n"
      << join_topics(pub, "            ")
      << "          </topics>\n          <partitions><partition>*</partition></partitions>\n        </publish>\n";
  }
  if (!sub.empty()) {
    x << "        <subscribe>\n          <topics>\n"
      << join_topics(sub, "            ")
      << "          </topics>\n          <partitions><partition>*</partition></partitions>\n        </subscribe>\n";
  }
  x << "      </allow_rule>\n      <default>DENY</default>\n    </grant>\n  </permissions>\n</dds>\n";
  return x.str();
}

std::vector<std::string> init(const InitOptions& o) {
  if (o.dir.empty()) throw SecurityError("finhil security init: no directory given");
  if (o.valid_days < 1 || o.valid_days > 36500)
    throw SecurityError(o.dir + ": validity of " + std::to_string(o.valid_days) + " days out of range [1, 36500]");
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(o.dir, ec);
  if (fs::exists(st)) {
    if (!fs::is_directory(st)) throw SecurityError(o.dir + ": exists and is not a directory");
    if (!o.force && !fs::is_empty(o.dir, ec))
      throw SecurityError(o.dir + ": exists and is not empty (use --force to overwrite its security files)");
  } else if (::mkdir(o.dir.c_str(), 0700) != 0) {
    throw SecurityError(o.dir + ": cannot create (" + std::strerror(errno) + ")");
  }
  std::vector<std::string> written;
  const auto put = [&](const std::string& path, const std::string& text, mode_t mode) {
    write_file(path, text, mode);
    written.push_back(path);
  };
  const std::string ca_cert_file = ca_cert_path(o.dir);
  Key ca_key = make_key(ca_key_path(o.dir));
  Cert ca = make_cert(ca_key.get(), "finhil-ca", nullptr, ca_key.get(), o.valid_days, ca_cert_file);
  put(ca_key_path(o.dir), key_pem(ca_key.get()), 0600);
  put(ca_cert_file, cert_pem(ca.get()), 0644);
  const std::string gov = governance_xml();
  put(governance_path(o.dir, false), gov, 0644);
  put(governance_path(o.dir), smime_sign(gov, ca.get(), ca_key.get(), governance_path(o.dir)), 0644);
  const std::time_t now = std::time(nullptr);
  const std::string nb = iso_utc(now - 3600);
  const std::string na = iso_utc(now + static_cast<std::time_t>(o.valid_days) * 86400);
  for (std::string_view role : kRoles) {
    Key k = make_key(key_path(o.dir, role));
    Cert c = make_cert(k.get(), "finhil-" + std::string(role), ca.get(), ca_key.get(), o.valid_days,
                       cert_path(o.dir, role));
    put(key_path(o.dir, role), key_pem(k.get()), 0600);
    put(cert_path(o.dir, role), cert_pem(c.get()), 0644);
    const std::string perm = permissions_xml(role, nb, na);
    put(permissions_path(o.dir, role, false), perm, 0644);
    put(permissions_path(o.dir, role), smime_sign(perm, ca.get(), ca_key.get(), permissions_path(o.dir, role)), 0644);
  }
  return written;
}

std::vector<CheckItem> check(const std::string& dir, const std::vector<std::string>& roles_in) {
  std::vector<CheckItem> out;
  const std::string ca_file = ca_cert_path(dir);
  Cert ca;
  out.push_back(item(ca_file, "self-signed CA certificate, valid now", [&] {
    ca = load_cert(ca_file);
    Key pub(X509_get_pubkey(ca.get()));
    if (X509_check_ca(ca.get()) == 0) fail(ca_file, "not a CA certificate (basicConstraints CA:TRUE missing)");
    if (X509_verify(ca.get(), pub.get()) != 1) fail(ca_file, "not self-signed (its signature does not verify)");
    const std::string why = verify_chain(ca.get(), ca.get());
    if (!why.empty()) fail(ca_file, why);
  }));
  if (!ca) return out;
  std::vector<std::string> roles = roles_in;
  if (roles.empty()) {
    for (std::string_view r : kRoles) {
      std::error_code ec;
      if (fs::exists(cert_path(dir, r), ec)) roles.emplace_back(r);
    }
    if (roles.empty()) out.push_back({cert_path(dir, "bench"), false, "no identity certificate (ROLE.cert.pem) in " + dir});
  }
  const std::string gov_file = governance_path(dir);
  out.push_back(item(gov_file, "S/MIME signature by the CA verifies", [&] {
    const std::string text = smime_verify(gov_file, ca.get(), ca_file);
    if (text.find("<domain_access_rules>") == std::string::npos) fail(gov_file, "signed, but not a governance document");
  }));
  for (const std::string& role : roles) {
    if (!known_role(role)) {
      out.push_back({cert_path(dir, role), false, "unknown role '" + role + "' (known: bench, plant, controller, observer)"});
      continue;
    }
    const std::string cf = cert_path(dir, role);
    std::string subject;
    out.push_back(item(cf, "chains to the CA, valid now, matches " + key_path(dir, role), [&] {
      Cert c = load_cert(cf);
      const std::string why = verify_chain(c.get(), ca.get());
      if (!why.empty()) fail(cf, "does not verify against " + ca_file + ": " + why);
      Key k = load_key(key_path(dir, role));
      if (X509_check_private_key(c.get(), k.get()) != 1) fail(key_path(dir, role), "does not match " + cf);
      subject = name_text(X509_get_subject_name(c.get()));
    }));
    const std::string kf = key_path(dir, role);
    out.push_back(item(kf, "private (mode 0600 or stricter)", [&] {
      struct stat s {};
      if (::stat(kf.c_str(), &s) != 0) fail(kf, std::string("cannot stat (") + std::strerror(errno) + ")");
      if ((s.st_mode & 077) != 0) fail(kf, "readable by group or others (chmod 600)");
    }));
    const std::string pf = permissions_path(dir, role);
    out.push_back(item(pf, "S/MIME signature by the CA verifies, grant names the identity's subject", [&] {
      const std::string text = smime_verify(pf, ca.get(), ca_file);
      if (!subject.empty() && text.find("<subject_name>" + subject + "</subject_name>") == std::string::npos)
        fail(pf, "no grant for the subject " + subject + " of " + cf);
    }));
  }
  return out;
}

void require_valid(const std::string& dir, std::string_view role) {
  if (!known_role(role))
    throw SecurityError(dir + ": unknown security role '" + std::string(role) +
                        "' (known: bench, plant, controller, observer)");
  for (const CheckItem& i : check(dir, {std::string(role)})) {
    if (!i.ok) throw SecurityError(i.detail.rfind(i.file, 0) == 0 ? i.detail : i.file + ": " + i.detail);
  }
}

}  // namespace finhil::dds::security
