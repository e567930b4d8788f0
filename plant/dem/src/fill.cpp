#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "plant/dem/engine.hpp"
#include "plant/dem/pick.hpp"

namespace rowfeed::plant::dem {

namespace {
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}
}  // namespace

std::string default_packing_cache_dir() {
  std::error_code ec;
  auto dir = std::filesystem::temp_directory_path(ec) / "rowfeed-dem-cache";
  std::filesystem::create_directories(dir, ec);
  return ec ? std::string() : dir.string();
}

std::string packing_key(const DemParams& p, const CellGeometry& c, std::uint64_t seed) {
  std::ostringstream o;
  o.precision(17);
  auto mat = [&](const Material& m) {
    o << m.shear_modulus_pa << ',' << m.poisson << ',' << m.density_kg_m3 << ';';
  };
  auto pair = [&](const PairCoefficients& k) {
    o << k.restitution << ',' << k.friction << ',' << k.rolling_friction << ','
      << k.cohesion_j_m3 << ';';
  };
  o << "v2;" << c.top_mm << ',' << c.bottom_mm << ',' << c.depth_mm << ';' << seed << ';';
  mat(p.particle);
  mat(p.cell);
  pair(p.particle_particle);
  pair(p.particle_cell);
  o << p.gravity_m_s2 << ';' << p.r_min_mm(c) << ',' << p.radius_ratio << ','
    << p.expected_solid_fraction << ';' << p.fill_dt_fraction_of_rayleigh << ';' << p.fill_fall_s << ',' << p.fill_rest_s << ',' << p.fill_overfill;
  return o.str();
}

Packing fill_cell(const DemParams& params, const CellGeometry& cell, std::uint64_t seed) {
  const double r_min = params.r_min_mm(cell), r_max = params.r_max_mm(cell);
  const double mean_r3 = (std::pow(r_max, 4) - std::pow(r_min, 4)) /
                         (4.0 * std::max(r_max - r_min, 1e-12));
  const double mean_v = 4.0 / 3.0 * std::numbers::pi * (r_max > r_min ? mean_r3 : r_min * r_min * r_min);
  const auto n_expect =
      static_cast<std::size_t>(params.expected_solid_fraction * cell.volume_mm3() / mean_v);
  const auto n_pour = static_cast<std::size_t>(params.fill_overfill * static_cast<double>(n_expect)) + 1;

  SplitMix64 rng{seed ^ 0x5EEDF111ull};
  std::vector<double> x, y, z, r;
  const double s = 2.0 * r_max * 1.04;
  const double b = 0.5 * cell.bottom_mm, slope = 0.5 * (cell.top_mm - cell.bottom_mm) / cell.depth_mm;
  for (double zl = r_max * 1.05; x.size() < n_pour; zl += s) {
    const double half = b + slope * (zl - r_max) - r_max * 1.2;  // inside the funnel planes
    const int nside = std::max(1, static_cast<int>(2.0 * half / s) + 1);
    const double start = -0.5 * (nside - 1) * s;
    for (int iy = 0; iy < nside && x.size() < n_pour; ++iy)
      for (int ix = 0; ix < nside && x.size() < n_pour; ++ix) {
        const double rr = r_min + (r_max - r_min) * rng.uniform();
        x.push_back(start + ix * s + 0.04 * s * (rng.uniform() - 0.5));
        y.push_back(start + iy * s + 0.04 * s * (rng.uniform() - 0.5));
        z.push_back(zl);
        r.push_back(rr);
      }
  }
  auto to_m = [](std::vector<double> v) {
    for (double& a : v) a *= 1e-3;
    return v;
  };
  DemParams fp = params;
  fp.dt_fraction_of_rayleigh = params.fill_dt_fraction_of_rayleigh;
  fp.dt_s = 0.0;
  fp.inertia_scale = 1.0;  // the packing is physical whatever the pick uses
  fp.rotational_inertia_scale = 1.0;
  fp.engine = EngineKind::reference;  // one packing for both engines (not in packing_key)
  // and for both contact laws (not in packing_key): a pick under the hysteretic law starts
  // with the settled overlaps as permanent set (Engine::start_plastically_set).
  fp.contact_law = ContactLaw::hertz;
  Engine e(fp);
  e.set_cell(cell);
  e.set_particles(to_m(x), to_m(y), to_m(z), to_m(r));
  auto run_for = [&](double t) {
    const auto n = static_cast<std::uint64_t>(std::ceil(t / e.dt_s()));
    for (std::uint64_t k = 0; k < n; ++k) e.step();
  };
  run_for(params.fill_fall_s);
  std::vector<char> keep(e.size());
  const double rim = cell.depth_mm * 1e-3;
  for (std::size_t i = 0; i < e.size(); ++i) keep[i] = e.z[i] + e.r[i] <= rim ? 1 : 0;
  e.keep_particles(keep);
  run_for(params.fill_rest_s);

  Packing p;
  p.cell = cell;
  p.seed = seed;
  p.r_min_mm = r_min;
  p.r_max_mm = r_max;
  p.steps = e.steps();
  std::vector<double> tops;
  double vol = 0.0;
  for (std::size_t i = 0; i < e.size(); ++i) {
    p.x_mm.push_back(e.x[i] * 1e3);
    p.y_mm.push_back(e.y[i] * 1e3);
    p.z_mm.push_back(e.z[i] * 1e3);
    p.r_mm.push_back(e.r[i] * 1e3);
    tops.push_back((e.z[i] + e.r[i]) * 1e3);
    vol += 4.0 / 3.0 * std::numbers::pi * std::pow(e.r[i] * 1e3, 3);
  }
  p.top_mm = percentile(tops, 0.98);
  CellGeometry filled = cell;
  filled.depth_mm = p.top_mm;
  filled.top_mm = cell.bottom_mm + (cell.top_mm - cell.bottom_mm) * p.top_mm / cell.depth_mm;
  p.solid_fraction = vol / filled.volume_mm3();
  p.contacts_per_particle =
      e.size() ? 2.0 * static_cast<double>(e.contact_count()) / static_cast<double>(e.size()) : 0.0;
  return p;
}

namespace {
void write_packing(const std::string& path, const std::string& key, const Packing& p) {
  std::ofstream f(path + ".tmp", std::ios::binary);
  if (!f) return;  // cache is best effort
  const std::uint64_t kl = key.size(), n = p.size();
  f.write(reinterpret_cast<const char*>(&kl), sizeof kl);
  f.write(key.data(), static_cast<std::streamsize>(kl));
  f.write(reinterpret_cast<const char*>(&n), sizeof n);
  const double hdr[6] = {p.top_mm, p.solid_fraction, p.contacts_per_particle, p.r_min_mm,
                         p.r_max_mm, static_cast<double>(p.steps)};
  f.write(reinterpret_cast<const char*>(hdr), sizeof hdr);
  for (const auto* v : {&p.x_mm, &p.y_mm, &p.z_mm, &p.r_mm})
    f.write(reinterpret_cast<const char*>(v->data()), static_cast<std::streamsize>(n * sizeof(double)));
  f.close();
  if (f) std::rename((path + ".tmp").c_str(), path.c_str());
}

bool read_packing(const std::string& path, const std::string& key, Packing& p) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  std::uint64_t kl = 0, n = 0;
  f.read(reinterpret_cast<char*>(&kl), sizeof kl);
  if (!f || kl != key.size()) return false;
  std::string k(kl, '\0');
  f.read(k.data(), static_cast<std::streamsize>(kl));
  if (k != key) return false;
  f.read(reinterpret_cast<char*>(&n), sizeof n);
  double hdr[6];
  f.read(reinterpret_cast<char*>(hdr), sizeof hdr);
  if (!f || n > 10000000) return false;
  for (auto* v : {&p.x_mm, &p.y_mm, &p.z_mm, &p.r_mm}) {
    v->resize(n);
    f.read(reinterpret_cast<char*>(v->data()), static_cast<std::streamsize>(n * sizeof(double)));
  }
  if (!f) return false;
  p.top_mm = hdr[0];
  p.solid_fraction = hdr[1];
  p.contacts_per_particle = hdr[2];
  p.r_min_mm = hdr[3];
  p.r_max_mm = hdr[4];
  p.steps = static_cast<std::uint64_t>(hdr[5]);
  return true;
}
}  // namespace

std::shared_ptr<const Packing> PackingCache::get(const DemParams& params, const CellGeometry& cell,
                                                 std::uint64_t seed) {
  const std::string key = packing_key(params, cell, seed);
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = mem_.find(key);
    if (it != mem_.end()) return it->second;
  }
  auto p = std::make_shared<Packing>();
  char name[64];
  std::snprintf(name, sizeof name, "/dem_pack_%016llx.bin",
                static_cast<unsigned long long>(fnv1a(key)));
  const std::string path = dir_.empty() ? std::string() : dir_ + name;
  if (path.empty() || !read_packing(path, key, *p)) {
    *p = fill_cell(params, cell, seed);
    if (!path.empty()) write_packing(path, key, *p);
  }
  p->cell = cell;
  p->seed = seed;
  std::lock_guard<std::mutex> lock(mu_);
  auto [it, inserted] = mem_.emplace(key, p);
  return it->second;
}

}  // namespace rowfeed::plant::dem
