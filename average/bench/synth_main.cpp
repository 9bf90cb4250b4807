// average_synth: writes a synthetic particle file the size of a vane cell for the averaging
// benchmark: a jittered simple cubic packing filling the annulus between the vane tip and the
// outer wall (full cell), a Couette-like azimuthal flow with velocity noise, and ~3 contacts
// per particle (its +x, +y, +z lattice neighbours) with compressive forces.
#include <CLI/CLI.hpp>

#include <cmath>
#include <random>

#include "average/synthetic.hpp"
#include "error.hpp"

int main(int argc, char** argv) {
  return vc::run_tool("average_synth", [&] {
    std::string out;
    long target = 432000;  // particles
    int S = 10;            // snapshots
    double Ri_d = 27.5, Ro_d = 57.5, H_d = 38.0, d = 1e-3;
    CLI::App app{"synthetic particle file for the average benchmark"};
    app.add_option("--out", out, "particle file to write")->required();
    app.add_option("--particles", target, "about this many particles")->capture_default_str();
    app.add_option("--snapshots", S, "snapshots")->capture_default_str();
    app.add_option("--Ri", Ri_d, "inner radius / d")->capture_default_str();
    app.add_option("--Ro", Ro_d, "outer radius / d")->capture_default_str();
    app.add_option("--height", H_d, "bed height / d")->capture_default_str();
    app.parse(argc, argv);
    const double kPi = 3.14159265358979323846;
    const double Ri = Ri_d * d, Ro = Ro_d * d, H = H_d * d;
    // Lattice spacing for `target` particles in the annulus the centres may occupy.
    double a = d;
    for (int it = 0; it < 20; ++it) {
      const double ri = Ri + 0.5 * a, ro = Ro - 0.5 * a;
      a = std::cbrt(kPi * (ro * ro - ri * ri) * std::floor(H / a) * a / target);
    }
    const int n = static_cast<int>(std::ceil(Ro / a)) + 1, nzl = static_cast<int>(H / a);
    std::vector<long> index(static_cast<size_t>(2 * n + 1) * (2 * n + 1) * nzl, -1);
    std::vector<double> base;
    auto id = [&](int i, int j, int k) {
      return (static_cast<size_t>(i + n) * (2 * n + 1) + (j + n)) * nzl + k;
    };
    for (int i = -n; i <= n; ++i)
      for (int j = -n; j <= n; ++j) {
        const double x = (i + 0.5) * a, y = (j + 0.5) * a, r = std::hypot(x, y);
        if (r < Ri + 0.5 * a || r > Ro - 0.5 * a) continue;
        for (int k = 0; k < nzl; ++k) {
          index[id(i, j, k)] = static_cast<long>(base.size() / 3);
          base.insert(base.end(), {x, y, (k + 0.5) * a});
        }
      }
    const size_t N = base.size() / 3;
    const double R = 0.45 * std::min(a, d);
    vc::average::SamplesHeader h;
    h.d_mean = d;
    h.Ri = Ri;
    h.Ro = Ro;
    h.bed_height = H;
    h.omega = 1.0;
    vc::average::SamplesWriter w(out, h, std::vector<double>(N, R));
    std::mt19937 rng(7);
    std::normal_distribution<double> g(0, 1);
    const double vin = 0.02;
    for (int s = 0; s < S; ++s) {
      vc::average::SnapshotData sd;
      sd.time = 0.1 * s;
      sd.position.resize(3 * N);
      sd.velocity.resize(3 * N);
      for (size_t p = 0; p < N; ++p) {
        for (int c = 0; c < 3; ++c) sd.position[3 * p + c] = base[3 * p + c] + 0.05 * a * g(rng);
        const double x = sd.position[3 * p], y = sd.position[3 * p + 1], r = std::hypot(x, y);
        const double vt = vin * std::exp(-(r - Ri) / (5 * d));
        sd.velocity[3 * p] = -vt * y / r + 1e-3 * g(rng);
        sd.velocity[3 * p + 1] = vt * x / r + 1e-3 * g(rng);
        sd.velocity[3 * p + 2] = 1e-3 * g(rng);
      }
      for (int i = -n; i <= n; ++i)
        for (int j = -n; j <= n; ++j)
          for (int k = 0; k < nzl; ++k) {
            const long p = index[id(i, j, k)];
            if (p < 0) continue;
            const long nb[3] = {i < n ? index[id(i + 1, j, k)] : -1,
                                j < n ? index[id(i, j + 1, k)] : -1,
                                k + 1 < nzl ? index[id(i, j, k + 1)] : -1};
            for (long q : nb) {
              if (q < 0) continue;
              sd.ci.push_back(p);
              sd.cj.push_back(q);
              const double f = 0.01 * (1 + 0.3 * g(rng));
              double l[3];
              for (int c = 0; c < 3; ++c) l[c] = sd.position[3 * q + c] - sd.position[3 * p + c];
              const double len = std::sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
              for (int c = 0; c < 3; ++c) {
                sd.branch.push_back(l[c]);
                sd.force.push_back(-f * l[c] / len);
              }
            }
          }
      w.add(sd);
    }
    w.close();
    std::printf("average_synth: %zu particles, %d snapshots -> %s\n", N, S, out.c_str());
    return 0;
  });
}
