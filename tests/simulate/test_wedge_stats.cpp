// Wedge against full cell, statistically: a tiny vane cell run as a 2-blade wedge
// (120 degrees, periodic seams) and as the full 6-blade cell made of three rotated copies of
// the same packing. Both are driven at the same speed for the same time; the mean azimuthal
// velocity v_theta(r) and the solid fraction phi(r) must agree within their statistical
// errors. Errors come from block averages over snapshots (blocks long compared with the
// velocity correlation time), profile values from all particle centres in annuli of 1 d.
#include <sys/wait.h>
#include <unistd.h>
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "h5.hpp"
#include "layout.hpp"

namespace L = vc::layout::samples;

namespace {
constexpr double kPi = 3.14159265358979323846;
std::string tmp(const std::string& name) {
  return "/tmp/vanecell_wstat_" + std::to_string(getpid()) + "_" + name;
}
int sim(const std::string& args) {
  const std::string cmd =
      std::string(VANECELL_BIN_DIR) + "/simulate " + args + " --quiet 2>/dev/null >/dev/null";
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}
std::string write(const std::string& name, const std::string& text) {
  const std::string p = tmp(name);
  std::ofstream(p) << text;
  return p;
}
std::string scene(int wedge_blades) {
  return "[geometry]\nkind = \"vane\"\nRi = 4.0\nRo = 12.0\nheight = 6.0\nHm = 5.0\nblades = 6\n"
         "blade_thickness = 1.0\nshaft_radius = 2.0\nwedge_blades = " +
         std::to_string(wedge_blades) + "\n[run]\nthreads = 2\n";
}

struct Profile {
  std::vector<double> v, v_se, phi, phi_se;
  std::vector<double> phi_drift;  // |mean of the later half of the blocks - earlier half|
  // the same profiles per 120-degree sector (the full cell has three: nearly independent
  // realisations of the wedge once chaos has separated the copies)
  std::vector<std::vector<double>> v_sector, phi_sector;
};

/// Block-averaged radial profiles of v_theta / (Omega Ri) and phi from snapshots s0.. of a
/// particle file, annuli of width d between Ri and Ro, heights z in [d, 5 d]. A sphere's
/// volume is split over the annuli by its radial extent [r - R, r + R] (a centre count in
/// 1 d annuli would be dominated by the wall-induced layering).
Profile profiles(const std::string& path, double angle, size_t s0, int nblocks) {
  auto f = vc::h5::File::open(path);
  const double d = 1e-3, Ri = 4 * d, Ro = 12 * d, omega = f.attr_double("/", L::attr_omega);
  const auto rad = f.read<double>(L::radius);
  const size_t N = rad.size(), S = f.shape(L::position)[0], nb = 8;
  REQUIRE(S > s0 + 2 * nblocks);
  const size_t per = (S - s0) / nblocks;
  const int nsec = static_cast<int>(std::lround(angle / (2 * kPi / 3)));
  std::vector<std::vector<double>> bv(nblocks, std::vector<double>(nb)), bp = bv;
  std::vector<std::vector<double>> secv(nsec, std::vector<double>(nb, 0)), secc = secv, secp = secv;
  for (int b = 0; b < nblocks; ++b) {
    std::vector<double> sv(nb, 0), cnt(nb, 0), vol(nb, 0);
    for (size_t s = s0 + b * per; s < s0 + (b + 1) * per; ++s) {
      const auto x = f.read_rows<double>(L::position, s, 1);
      const auto v = f.read_rows<double>(L::velocity, s, 1);
      const double t = f.read_rows<double>(L::time, s, 1)[0];
      for (size_t i = 0; i < N; ++i) {
        const double px = x[3 * i], py = x[3 * i + 1], pz = x[3 * i + 2], r = std::hypot(px, py);
        if (r + rad[i] <= Ri || r - rad[i] >= Ro || pz < d || pz > 5 * d) continue;
        // sector in the frame turning with the vane (where the wedge seams are)
        double th = std::atan2(py, px) - omega * t;
        th -= 2 * kPi * std::floor(th / (2 * kPi));
        const int sec = std::min(nsec - 1, static_cast<int>(th / (2 * kPi / 3)));
        const double pv = 4.0 / 3.0 * kPi * std::pow(rad[i], 3);
        for (size_t k = 0; k < nb; ++k) {
          const double lo = std::max(Ri + k * d, r - rad[i]),
                       hi = std::min(Ri + (k + 1) * d, r + rad[i]);
          if (hi <= lo) continue;
          const double w = pv * (hi - lo) / (2 * rad[i]);
          vol[k] += w;
          secp[sec][k] += w;
        }
        if (r <= Ri || r >= Ro) continue;
        const size_t k = std::min(nb - 1, size_t((r - Ri) / d));
        const double vt = (-py * v[3 * i] + px * v[3 * i + 1]) / r;
        sv[k] += vt;
        cnt[k] += 1;
        secv[sec][k] += vt;
        secc[sec][k] += 1;
      }
    }
    for (size_t k = 0; k < nb; ++k) {
      const double r0 = Ri + k * d, r1 = r0 + d, shell = 0.5 * angle * (r1 * r1 - r0 * r0) * 4 * d;
      bv[b][k] = sv[k] / std::max(cnt[k], 1.0) / (omega * Ri);
      bp[b][k] = vol[k] / per / shell;
    }
  }
  Profile p;
  const double nsnap = static_cast<double>(per) * nblocks;
  p.v_sector.assign(nsec, std::vector<double>(nb));
  p.phi_sector = p.v_sector;
  for (int q = 0; q < nsec; ++q)
    for (size_t k = 0; k < nb; ++k) {
      const double r0 = Ri + k * d, r1 = r0 + d,
                   shell = 0.5 * (2 * kPi / 3) * (r1 * r1 - r0 * r0) * 4 * d;
      p.v_sector[q][k] = secv[q][k] / std::max(secc[q][k], 1.0) / (omega * Ri);
      p.phi_sector[q][k] = secp[q][k] / nsnap / shell;
    }
  for (size_t k = 0; k < nb; ++k) {
    double mv = 0, mp = 0, vv = 0, vp = 0;
    for (int b = 0; b < nblocks; ++b) {
      mv += bv[b][k] / nblocks;
      mp += bp[b][k] / nblocks;
    }
    for (int b = 0; b < nblocks; ++b) {
      vv += std::pow(bv[b][k] - mv, 2) / (nblocks - 1);
      vp += std::pow(bp[b][k] - mp, 2) / (nblocks - 1);
    }
    p.v.push_back(mv);
    p.v_se.push_back(std::sqrt(vv / nblocks));
    p.phi.push_back(mp);
    p.phi_se.push_back(std::sqrt(vp / nblocks));
    double early = 0, late = 0;
    for (int b = 0; b < nblocks / 2; ++b) early += bp[b][k] / (nblocks / 2);
    for (int b = nblocks / 2; b < nblocks; ++b) late += bp[b][k] / (nblocks - nblocks / 2);
    p.phi_drift.push_back(std::fabs(late - early));
  }
  return p;
}
}  // namespace

TEST_CASE("wedge and full cell give the same v_theta(r) and phi(r) within statistical errors",
          "[physics][wedge][stats]") {
  const auto sw = write("wedge.toml", scene(2)), sf = write("full.toml", scene(6));
  const auto pack = tmp("pack.h5");
  REQUIRE(sim("pack --scene " + sw + " --out " + pack) == 0);
  // Both runs start from tables at the vane angle 0: the wedge from its pack, the full cell
  // from three copies rotated by 0, 120 and 240 degrees (the same packing, periodic).
  auto f = vc::h5::File::open(pack);
  const auto rad = f.read<double>(L::radius);
  const size_t N = rad.size();
  const size_t S = f.shape(L::position)[0];
  const auto x = f.read_rows<double>(L::position, S - 1, 1);
  const auto tarr = f.read<double>(L::time);
  const double back = -f.attr_double("/", L::attr_omega) * tarr.back();  // vane angle -> 0
  std::ofstream tw(tmp("wedge.tsv")), tf(tmp("full.tsv"));
  tw.precision(17);
  tf.precision(17);
  for (int copy = 0; copy < 3; ++copy) {
    const double a = back + copy * 2 * kPi / 3, c = std::cos(a), s = std::sin(a);
    for (size_t i = 0; i < N; ++i) {
      std::ostringstream line;
      line.precision(17);
      line << c * x[3 * i] - s * x[3 * i + 1] << " " << s * x[3 * i] + c * x[3 * i + 1] << " "
           << x[3 * i + 2] << " 0 0 0 0 0 0 " << rad[i] << "\n";
      tf << line.str();
      if (copy == 0) tw << line.str();
    }
  }
  tw.close();
  tf.close();
  // V = 0.1: tip speed 0.089 m/s; 0.47 s of flow, the first 0.19 s are spin-up.
  const std::string run = " --speed 0.1 --steps 100000 --sample-every 1000 --monitor-every 1000";
  REQUIRE(sim("run --scene " + sw + " --init " + tmp("wedge.tsv") + run + " --out " +
              tmp("w.h5")) == 0);
  REQUIRE(sim("run --scene " + sf + " --init " + tmp("full.tsv") + run + " --out " + tmp("f.h5")) ==
          0);
  const Profile pw = profiles(tmp("w.h5"), 2 * kPi / 3, 40, 6);
  const Profile pf = profiles(tmp("f.h5"), 2 * kPi, 40, 6);
  // Errors: block averages over time see the fluctuations of the flow, but not the frozen
  // disorder of the slow outer region, whose structure outlives the run. The full cell holds
  // three realisations of the wedge (its 120-degree sectors); their scatter s estimates that
  // part: a wedge (one realisation) carries s^2, the full cell (three) s^2/3.
  // compare(a, b, frozen): chi2 of v and phi over the annuli, frozen = the sector-scatter
  // weight of the difference (wedge - full: 1 + 1/3; full - full: 1/3 + 1/3)
  REQUIRE(pf.v_sector.size() == 3);
  const size_t nb = pw.v.size();
  // Those estimates come from 6 blocks and 3 sectors: few degrees of freedom, so in one run
  // they fall now and then far below the scatter between realisations (seed 1 after the
  // walls' batch moved to the pair tiles, 2026-12-22: phi in annulus 6 off by 0.013 with an
  // estimated error of 0.002, z = -6.5). The wedge-minus-full differences of 20 independent
  // realisations (packs of seeds 1, 3, 5-12, each run by two engine builds whose rounding
  // differs) have mean ~0 (|mean| < 2 SE in every annulus: no bias) and the rms below; a
  // run's error is not taken below them (largest |z| over the 20 then: 2.6).
  constexpr double kPhiScatter[8] = {0.0071, 0.0065, 0.0049, 0.0079,
                                     0.0074, 0.0074, 0.0060, 0.0043};
  constexpr double kVScatter[8] = {0.0381, 0.0208, 0.0078, 0.0047,
                                   0.0028, 0.0021, 0.0017, 0.0016};  // v / (Omega Ri)
  REQUIRE(nb == 8);
  auto compare = [&](const Profile& pa, const Profile& pb, double frozen, const char* what,
                     bool floors) {
    double chi2_v = 0, chi2_phi = 0;
    for (size_t k = 0; k < nb; ++k) {
      auto scatter = [&](const std::vector<std::vector<double>>& sec) {
        const double m = (sec[0][k] + sec[1][k] + sec[2][k]) / 3;
        double v2 = 0;
        for (int q = 0; q < 3; ++q) v2 += (sec[q][k] - m) * (sec[q][k] - m) / 2;
        return v2;
      };
      const double sv2 = scatter(pf.v_sector), sp2 = scatter(pf.phi_sector);
      const double ev =
          std::sqrt(pa.v_se[k] * pa.v_se[k] + pb.v_se[k] * pb.v_se[k] + sv2 * frozen + 1e-12);
      const double zv = (pa.v[k] - pb.v[k]) / (floors ? std::max(ev, kVScatter[k]) : ev);
      // Non-stationarity: the packing starts looser than the sheared bed and the outer annuli
      // are still compacting while they are sampled (annulus 7 of one run: phi 0.534 in the
      // first tenth, 0.556 at the start of the window, 0.563 at its end). When that slow
      // transient runs in one realization a little ahead of the other, the window means
      // differ by about the drift within the window, which neither the block errors
      // (fluctuations about a drifting mean) nor the sector scatter (sectors that compact
      // together) see: half the drift between the window's halves is added for each run.
      const double dw = 0.5 * pa.phi_drift[k], df = 0.5 * pb.phi_drift[k];
      const double ep = std::sqrt(pa.phi_se[k] * pa.phi_se[k] + pb.phi_se[k] * pb.phi_se[k] +
                                  sp2 * frozen + dw * dw + df * df + 1e-12);
      const double zp = (pa.phi[k] - pb.phi[k]) / (floors ? std::max(ep, kPhiScatter[k]) : ep);
      INFO(what << ": sector scatter of phi " << std::sqrt(sp2) << ", of v " << std::sqrt(sv2));
      INFO("annulus " << k << ": v/(Omega Ri) " << pa.v[k] << " +- " << pa.v_se[k] << " against "
                      << pb.v[k] << " +- " << pb.v_se[k] << " (z = " << zv << "); phi " << pa.phi[k]
                      << " +- " << pa.phi_se[k] << " (drift " << pa.phi_drift[k] << ") against "
                      << pb.phi[k] << " +- " << pb.phi_se[k] << " (drift " << pb.phi_drift[k]
                      << ") (z = " << zp << ")");
      CHECK(std::fabs(zv) < 4.0);
      CHECK(std::fabs(zp) < 4.0);
      chi2_v += zv * zv;
      chi2_phi += zp * zp;
    }
    return std::pair<double, double>(chi2_v, chi2_phi);
  };
  const auto [chi2_v, chi2_phi] = compare(pw, pf, 4.0 / 3.0, "wedge against full cell", true);
  // A bias of the slow outer region as a whole (the missed seam contacts of fe2fc5c packed it
  // 2 % denser, +0.012) shows in the mean difference over annuli 3-7 more than in any one:
  // its rms over the 20 realisations above is 0.0039 (largest 0.0073), bound at 3 of it (a
  // shift of +0.012 is caught in about half the runs; the annuli are not independent).
  double outer = 0;
  for (size_t k = 3; k < nb; ++k) outer += (pw.phi[k] - pf.phi[k]) / double(nb - 3);
  INFO("mean phi difference over annuli 3-7: " << outer);
  CHECK(std::fabs(outer) < 3 * 0.0039);
  // The flow is sheared: near the vane v/(Omega Ri) is O(0.5), far out it decays.
  CHECK(pw.v[0] > 0.2);
  CHECK(pw.v[0] > 3 * pw.v[nb - 1]);
  // The errors are estimated from 6 blocks and 3 sectors (few degrees of freedom), so z is
  // closer to a Student t with ~5 dof (variance 5/3) than to a unit normal: E[chi2] ~ 13 over
  // 8 annuli and the 99.9% point ~40. A single-annulus |z| < 4 and chi2 < 5 nb are the test
  // (before the seam-sweep rebuild fix the wedge's outer annuli were off by z = 5 to 8 with
  // the run's own errors; with the floors above that bias is what the outer mean checks).
  // Over the 20 realisations: chi2 phi 2.3-52 with the run's own errors, 1.5-15 with the
  // floors; chi2 v (12 of them) 1.9-29 and 1.9-14.
  INFO("chi2 v = " << chi2_v << ", chi2 phi = " << chi2_phi << " over " << nb << " annuli");
  CHECK(chi2_v < 5.0 * nb);
  CHECK(chi2_phi < 5.0 * nb);
#ifdef VC_MPI
  // The full cell again, decomposed over 2 ranks of 1 thread (2 sectors of 180 degrees):
  // the same statistics as on one process (the trajectories part after a few thousand steps,
  // so this is a comparison of two realisations, like the sectors').
  {
    const std::string cmd = "OMP_NUM_THREADS=1 " + std::string(VANECELL_ROOT) +
                            "/scripts/mpirun.sh 2 " + VANECELL_BIN_DIR + "/simulate run --scene " +
                            sf + " --run.threads 1 --init " + tmp("full.tsv") + run + " --out " +
                            tmp("m.h5") + " --quiet >/dev/null 2>&1";
    const int st = std::system(cmd.c_str());
    REQUIRE((WIFEXITED(st) && WEXITSTATUS(st) == 0));
    const Profile pm = profiles(tmp("m.h5"), 2 * kPi, 40, 6);
    const auto [cv, cp] = compare(pm, pf, 2.0 / 3.0, "2 ranks against 1", false);
    INFO("2 ranks against 1: chi2 v = " << cv << ", chi2 phi = " << cp << " over " << nb
                                        << " annuli");
    CHECK(cv < 5.0 * nb);
    CHECK(cp < 5.0 * nb);
  }
#endif
  for (const char* n :
       {"pack.h5", "wedge.tsv", "full.tsv", "w.h5", "f.h5", "w.xdmf", "f.xdmf", "m.h5", "m.xdmf"})
    std::remove(tmp(n).c_str());
}
