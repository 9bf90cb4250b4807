#include "simulate/run/schedule.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "error.hpp"

namespace vc::sim {

SteadyDetector::SteadyDetector(const SteadyParams& p, std::vector<std::string> names, double t0)
    : p_(p), names_(std::move(names)), nq_(names_.size()), t0_(t0) {
  if (!(p_.block > 0)) throw Error("steady-state block length must be > 0");
  if (p_.agree < 1 || p_.sub_blocks < 2)
    throw Error("steady-state criterion needs K >= 1 and >= 2 sub-blocks");
  sub_sum_.assign(p_.sub_blocks * nq_, 0.0);
  sub_n_.assign(p_.sub_blocks, 0.0);
  dev_.assign(nq_, 0.0);
}

long SteadyDetector::block_of(double t) const {
  return static_cast<long>(std::floor((t - t0_) / p_.block));
}

bool SteadyDetector::add(double t, const std::vector<double>& v) {
  if (v.size() != nq_) throw Error("internal: steady detector got the wrong number of values");
  const long b = block_of(t);
  while (b > cur_) close_block();  // a sample past the block closes it (and empty ones)
  if (b < cur_) return steady_;    // before t0: ignored
  const double pos = (t - t0_ - cur_ * p_.block) / p_.block;
  const int s = std::min(p_.sub_blocks - 1, std::max(0, static_cast<int>(pos * p_.sub_blocks)));
  for (size_t q = 0; q < nq_; ++q) sub_sum_[s * nq_ + q] += v[q];
  sub_n_[s] += 1;
  return steady_;
}

void SteadyDetector::close_block() {
  // block mean = mean of the sub-block means; SE = sd(sub-block means) / sqrt(n_sub)
  std::vector<double> m(nq_, 0.0), se(nq_, 0.0);
  int ns = 0;
  for (int s = 0; s < p_.sub_blocks; ++s) ns += sub_n_[s] > 0;
  for (size_t q = 0; q < nq_; ++q) {
    double sum = 0, sum2 = 0;
    for (int s = 0; s < p_.sub_blocks; ++s) {
      if (sub_n_[s] == 0) continue;
      const double x = sub_sum_[s * nq_ + q] / sub_n_[s];
      sum += x;
      sum2 += x * x;
    }
    if (ns > 0) m[q] = sum / ns;
    if (ns > 1)
      se[q] = std::sqrt(std::max(0.0, (sum2 - sum * sum / ns) / (ns - 1)) / ns);
    else
      se[q] = std::numeric_limits<double>::infinity();  // an unmeasured block never counts
  }
  std::fill(sub_sum_.begin(), sub_sum_.end(), 0.0);
  std::fill(sub_n_.begin(), sub_n_.end(), 0.0);
  means_.push_back(m);
  se_.push_back(se);
  ++cur_;
  if (steady_) return;
  const size_t b = means_.size() - 1;
  if (b == 0) return;
  std::vector<double> dev(nq_, 0.0);
  if (agree(b - 1, b, &dev))
    ++run_;
  else
    run_ = 0;
  const size_t K = p_.agree;
  if (run_ >= static_cast<long>(K) && b >= K) {
    std::vector<double> d2(nq_, 0.0);
    for (size_t k = 0; k < K; ++k) agree(b - k - 1, b - k, &d2);  // worst over the K pairs
    const bool drift_ok = agree(b - K, b, &d2);
    dev_ = d2;
    if (drift_ok) {
      steady_ = true;
      steady_time_ = t0_ + (b + 1) * p_.block;
    }
  } else {
    dev_ = dev;
  }
}

bool SteadyDetector::agree(size_t a, size_t b, std::vector<double>* dev) const {
  bool ok = true;
  for (size_t q = 0; q < nq_; ++q) {
    const double dm = std::fabs(means_[b][q] - means_[a][q]);
    const double allowed =
        std::max(2.0 * std::sqrt(se_[a][q] * se_[a][q] + se_[b][q] * se_[b][q]),
                 p_.tol * std::max(std::fabs(means_[a][q]), std::fabs(means_[b][q])));
    double z =
        allowed > 0 ? dm / allowed : (dm > 0 ? std::numeric_limits<double>::infinity() : 0.0);
    if (!std::isfinite(allowed)) z = std::numeric_limits<double>::infinity();
    if (!(z <= 1)) ok = false;
    (*dev)[q] = std::max((*dev)[q], z);
  }
  return ok;
}

std::vector<double> SteadyDetector::last_means() const {
  return means_.empty() ? std::vector<double>(nq_, 0.0) : means_.back();
}

std::string SteadyDetector::describe() const {
  char b[512];
  std::snprintf(b, sizeof b,
                "block means of %zu monitor quantities over blocks of %.6g s agree (|dm| <= max(2 "
                "SE, %.3g rel.)) "
                "for %d consecutive block pairs and block b vs b-%d; %s after %ld blocks; worst "
                "|dm|/allowed:",
                nq_, p_.block, p_.tol, p_.agree, p_.agree, steady_ ? "met" : "NOT met", blocks());
  std::string s = b;
  for (size_t q = 0; q < nq_; ++q) {
    std::snprintf(b, sizeof b, " %s %.3g", names_[q].c_str(), dev_[q]);
    s += b;
  }
  return s;
}

std::vector<double> SteadyDetector::save() const {
  std::vector<double> s = {t0_,          double(cur_),         double(run_), steady_ ? 1.0 : 0.0,
                           steady_time_, double(means_.size())};
  s.insert(s.end(), sub_sum_.begin(), sub_sum_.end());
  s.insert(s.end(), sub_n_.begin(), sub_n_.end());
  s.insert(s.end(), dev_.begin(), dev_.end());
  for (size_t b = 0; b < means_.size(); ++b) {
    s.insert(s.end(), means_[b].begin(), means_[b].end());
    s.insert(s.end(), se_[b].begin(), se_[b].end());
  }
  return s;
}

void SteadyDetector::restore(const std::vector<double>& s) {
  const size_t head = 6 + sub_sum_.size() + sub_n_.size() + nq_;
  if (s.size() < head) throw Error("checkpoint: corrupt steady-state record");
  t0_ = s[0];
  cur_ = static_cast<long>(s[1]);
  run_ = static_cast<long>(s[2]);
  steady_ = s[3] != 0;
  steady_time_ = s[4];
  const size_t nb = static_cast<size_t>(s[5]);
  if (s.size() != head + nb * 2 * nq_) throw Error("checkpoint: corrupt steady-state record");
  size_t k = 6;
  for (auto& x : sub_sum_) x = s[k++];
  for (auto& x : sub_n_) x = s[k++];
  for (auto& x : dev_) x = s[k++];
  means_.assign(nb, std::vector<double>(nq_));
  se_.assign(nb, std::vector<double>(nq_));
  for (size_t b = 0; b < nb; ++b) {
    for (auto& x : means_[b]) x = s[k++];
    for (auto& x : se_[b]) x = s[k++];
  }
}

// --- shear rate next to the tip -----------------------------------------------------------

ShearEstimator::ShearEstimator(double Ri, double d, double zmin) : Ri_(Ri), d_(d), zmin_(zmin) {}

void ShearEstimator::add(long block, const Particles& p) {
  if (block < 0) return;
  if (acc_.size() <= static_cast<size_t>(block))
    acc_.resize(block + 1, std::vector<double>(3 * kBins, 0.0));
  auto& a = acc_[block];
  const double w = 0.5 * d_;
  for (size_t i = 0; i < p.n_real; ++i) {
    if (p.z[i] < zmin_) continue;
    const double r = std::hypot(p.x[i], p.y[i]);
    const int k = static_cast<int>(std::floor((r - Ri_) / w));
    if (k < 0 || k >= kBins) continue;
    const double vt = (p.x[i] * p.vy[i] - p.y[i] * p.vx[i]) / r;  // v_theta
    a[k] += vt / r;
    a[kBins + k] += 1;
    a[2 * kBins + k] += r;
  }
}

double ShearEstimator::gamma_dot(long from, long to, double* samples) const {
  std::vector<double> sum(kBins, 0.0), cnt(kBins, 0.0), rs(kBins, 0.0);
  for (long b = std::max(0L, from); b <= to && b < static_cast<long>(acc_.size()); ++b)
    for (int k = 0; k < kBins; ++k) {
      sum[k] += acc_[b][k];
      cnt[k] += acc_[b][kBins + k];
      rs[k] += acc_[b][2 * kBins + k];
    }
  // least-squares slope of omega(r) over the populated bins
  double sx = 0, sy = 0, sxx = 0, sxy = 0, n = 0, tot = 0;
  for (int k = 0; k < kBins; ++k) {
    tot += cnt[k];
    if (cnt[k] == 0) continue;
    const double r = rs[k] / cnt[k], om = sum[k] / cnt[k];  // mean radius of the bin's particles
    sx += r;
    sy += om;
    sxx += r * r;
    sxy += r * om;
    n += 1;
  }
  if (samples) *samples = tot;
  if (n < 2) return 0;
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  const double g = -(Ri_ + d_) * slope;
  return std::isfinite(g) && g > 0 ? g : 0;
}

std::vector<double> ShearEstimator::save() const {
  std::vector<double> s = {double(acc_.size())};
  for (const auto& a : acc_) s.insert(s.end(), a.begin(), a.end());
  return s;
}

void ShearEstimator::restore(const std::vector<double>& s) {
  if (s.empty()) throw Error("checkpoint: corrupt shear-rate record");
  const size_t nb = static_cast<size_t>(s[0]);
  if (s.size() != 1 + nb * 3 * kBins) throw Error("checkpoint: corrupt shear-rate record");
  acc_.assign(nb, std::vector<double>(3 * kBins));
  size_t k = 1;
  for (auto& a : acc_)
    for (auto& x : a) x = s[k++];
}

SamplePlan plan_sampling(double gamma_dot, double strain, long snapshots, double dt) {
  if (!(gamma_dot > 0) || !std::isfinite(gamma_dot))
    throw Error("internal: no shear rate to plan the sampling");
  if (!(strain > 0)) throw Error("--strain must be > 0");
  return plan_window(strain / gamma_dot, gamma_dot, snapshots, dt);
}

SamplePlan plan_window(double window, double gamma_dot, long snapshots, double dt) {
  if (!(window > 0) || !std::isfinite(window)) throw Error("--window must be > 0");
  if (snapshots < 2)
    throw Error(
        "--snapshots must be >= 2 for the automatic schedule (the window spans first to last)");
  SamplePlan p;
  p.snapshots = snapshots;
  p.sample_every = std::max(1L, static_cast<long>(std::ceil(window / ((snapshots - 1) * dt))));
  p.window = (snapshots - 1) * p.sample_every * dt;
  p.strain = gamma_dot * p.window;
  return p;
}

}  // namespace vc::sim
