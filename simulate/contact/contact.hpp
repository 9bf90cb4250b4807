// Contact laws composed of parts (cf. LAMMPS' granular sub-models, MercuryDPM's
// Species<Normal, Friction, ...>): a normal part, a tangential part and a rolling part, chosen
// by scene keys (material.normal, material.tangential, material.rolling) and combined at
// compile time in ContactModel<N, T, R, C>, so that a scene pays only for the parts it
// switches on. Each part declares its history size (doubles per contact, stored beside the
// neighbour list), its force or torque, and its parameters' checks; the model's history is
// the concatenation [normal | tangential | rolling | cohesion] (today's parts: tangential
// and rolling). The normal part also says where a contact begins and its contact radius.
//
// Every part sees one contact through ContactIn: unit normal n from the partner towards i,
// overlap delta > 0, effective radius R* and mass m*, contact radius a = sqrt(R* delta), the
// velocity of i's surface relative to the partner's at the contact point, and the relative
// angular velocity omega_i - omega_partner. A wall is a partner of infinite radius and mass
// (R* = R_i, m* = m_i).
//
// Normal parts (force magnitude Fn >= 0, never attractive):
//   hertz: Fn = (4/3) E* a delta - 2 sqrt(5/6) |beta| sqrt(Sn m*) v_n, Sn = 2 E* a,
//          E* = Y / (2 (1 - nu^2)), beta = ln e / sqrt(ln^2 e + pi^2) (LIGGGHTS `hertz`).
//   hooke: Fn = kn delta - gamma_n v_n, gamma_n = 2 |beta| sqrt(kn m*): a linear
//          spring-dashpot whose restitution is exactly e (before the Fn >= 0 clamp) and whose
//          contact time is t_c = pi / sqrt(kn/m* - (gamma_n / 2 m*)^2). kn is one constant:
//          material.hooke_kn, or (0) the LIGGGHTS `hooke` stiffness of two mean spheres at the
//          characteristic impact speed material.hooke_velocity,
//          kn = (16/15) sqrt(R*) E* (15 m* v^2 / (16 sqrt(R*) E*))^(1/5),
//          for which the peak overlap of an impact at v equals Hertz's.
// Tangential parts (force Ft in the tangent plane, |Ft| <= mu Fn):
//   mindlin: history spring xi (3 doubles), integrated from the tangential slip velocity and
//          projected into the current tangent plane every step, St = 8 G* a,
//          G* = Y / (4 (2 - nu)(1 + nu)), Ft = -St xi - 2 sqrt(5/6) |beta| sqrt(St m*) v_t.
//          Coulomb cap as LIGGGHTS' `tangential history`: if the spring alone exceeds mu Fn
//          the contact slides, xi is rescaled to St |xi| = mu Fn and Ft = -St xi (no dashpot);
//          otherwise spring + dashpot, its magnitude capped at mu Fn with the spring kept.
//          (Rescaling xi to absorb the dashpot, the LAMMPS form, would store the large dashpot
//          force of the first contact steps in the spring and push the sphere forward.)
//   none:  no tangential force (frictionless spheres never spin up).
// Rolling parts (torque M on i, -M on the partner):
//   none.
//   epsd:  elastic-plastic spring-dashpot rolling resistance without its dashpot (the
//          "EPSD2" form of LIGGGHTS' rolling_friction epsd2): a rolling spring torque (3
//          doubles of history) loaded by the relative rolling angular velocity (omega_i -
//          omega_j with its twisting component along n removed), M += -k_r omega_r dt,
//          k_r = 2.25 k_n mu_r^2 R*^2 (k_n = Fn_elastic / delta of the normal part), kept in
//          the tangent plane and capped at |M| <= mu_r R* Fn. In steady rolling the cap holds:
//          a constant torque mu_r R* Fn opposing the rolling, so a sphere on a plane
//          decelerates at (5/7) mu_r g; the spring lets it come to rest instead of chattering.
// Cohesion parts (an attractive normal force added to the normal part's Fn >= 0):
//   none.
//   sjkr:  the simplified JKR cohesion of LIGGGHTS' `cohesion sjkr`: Fc = -k_c A while the
//          surfaces overlap, A the area of the circle where the undeformed surfaces intersect
//          (two spheres: A = pi a^2, a^2 = delta (2(Ri+Rj) - delta)(2Ri - delta)(2Rj - delta)
//          / (4 r^2), r the centre distance; sphere and wall: A = pi delta (2 Ri - delta)),
//          k_c = material.cohesion_energy_density / J m-3. The Coulomb and rolling caps see
//          |Fn + Fc| (as LIGGGHTS' tangential history does).
//
// Adding a part: write its struct below (kName, kLabel, kHist, its parameters' check and
// constants, its evaluation), add it to its slot's list (NormalParts ... CohesionParts), and
// give its parameters scene keys (common/scene.hpp, contact/scene_law.cpp). The engine runs
// every combination of the lists (with_model), instantiated at compile time.
#pragma once
#include <cmath>
#include <string>
#include <type_traits>
#include <utility>

namespace vc::sim {

/// What every part of a law sees of one contact (see the header comment).
struct ContactIn {
  double nx, ny, nz;  // unit normal, partner -> i
  double delta;       // overlap > 0 / m
  double Rs, ms;      // effective radius / m, effective mass / kg
  double a;           // contact radius sqrt(R* delta) / m
  double q;           // sqrt(a m*): both dashpots of Hertz-Mindlin scale with it
  double vx, vy, vz;  // velocity of i's surface relative to the partner's / m s-1
  double wx, wy, wz;  // omega_i - omega_partner / rad s-1 (rolling parts only)
  // squared radius of the circle where the undeformed surfaces intersect / m2 (set only for
  // a model whose parts need it: Model::kLens)
  double lens2;
};

/// Result of one contact evaluation.
struct ContactOut {
  double fx, fy, fz;     // total force on i / N
  double ftx, fty, ftz;  // its tangential part (the caller turns it into torques) / N
  double fn;             // normal force magnitude (>= 0) / N
  double mx, my, mz;     // rolling torque on i (the partner gets -M) / N m
  double vn;             // normal velocity (< 0: approaching) / m s-1
};

/// What a scene chooses of a law: its parts by name and every parameter they read.
struct LawParams {
  std::string normal = "hertz", tangential = "mindlin", rolling = "none", cohesion = "none";
  double young = 0, poisson = 0, restitution = 0;  // Pa, -, -
  double friction = 0;                             // particle-particle sliding friction
  double rolling_friction = 0;                     // epsd: mu_r
  double hooke_kn = 0;        // hooke: stiffness / N m-1 (0: from hooke_velocity)
  double hooke_velocity = 0;  // hooke: impact speed at which its peak overlap is Hertz's / m s-1
  double cohesion_energy_density = 0;  // sjkr: k_c / J m-3
  double r_ref = 0, m_ref = 0;         // a mean sphere's radius / m and mass / kg (hooke_kn = 0)
};

/// The runtime description of a law: which part of each slot (an index into the slot's list
/// below), and every constant the parts need. The engine turns it into one compile-time
/// ContactModel (with_model).
struct ContactLaw {
  int normal = 0, tangential = 0, rolling = 0, cohesion = 0;  // HertzNormal, Mindlin, none, none
  double E_star = 0;                                          // effective Young's modulus / Pa
  double G_star = 0;                                          // effective shear modulus / Pa
  double beta = 0;                                            // ln e / sqrt(ln^2 e + pi^2), <= 0
  double c_damp = 0;                                          // -2 sqrt(5/6) beta >= 0
  double kn43 = 0;                                            // (4/3) E*
  double sqrt_2E = 0;  // sqrt(2 E*): sqrt(Sn m*) = sqrt_2E (R* delta)^(1/4) sqrt(m*)
  double t_ratio = 0;  // sqrt(St / Sn) = sqrt(4 G* / E*)
  double kt8 = 0;      // 8 G*
  double mu = 0;       // particle-particle sliding friction
  double kn = 0;       // hooke: normal stiffness / N m-1
  double gn = 0;       // hooke: gamma_n / sqrt(m*) = 2 |beta| sqrt(kn) / sqrt(N m-1)
  double mu_r = 0;     // epsd: rolling friction coefficient (dimensionless; torque mu_r R* Fn)
  double k_c = 0;      // sjkr: cohesion energy density / J m-3

  /// Hertz-Mindlin of one material (no rolling resistance, no cohesion).
  static ContactLaw from_material(double young, double poisson, double restitution,
                                  double friction);
  /// The law of these parts and parameters. Throws vc::Error (one line) for an unknown name,
  /// a parameter out of range or a combination the engine cannot run.
  static ContactLaw from_parts(const LawParams& p);

  /// Whether part P is this law's part of its slot.
  template <class P>
  bool uses() const;
  /// "hertz+mindlin", "hooke+frictionless+epsd", "hertz+mindlin+sjkr", ...
  std::string name() const;
  /// Collision time of a pair of effective mass m*, radius R* meeting at normal speed v: the
  /// Hertz time 2.87 (m*^2 / (R* E*^2 v))^(1/5), or Hooke's damped t_c (independent of v).
  double collision_time(double mstar, double Rstar, double v) const;
  /// The time scale the time step is a fraction of (run.dt_fraction): the Rayleigh time of
  /// the smallest sphere for hertz; the Hooke collision time of two smallest spheres for hooke.
  double time_scale(double r_min, double rho, double young, double poisson) const;
};

// (the parts' own formulas of time scales, below)
inline double rayleigh_time(double R, double rho, double young, double poisson);
inline double hertz_time(double mstar, double Rstar, double E_star, double v);
inline double hooke_time(const ContactLaw& L, double mstar);

/// The slots of a law, each a list of parts.
enum class Slot { Normal, Tangential, Rolling, Cohesion };

// --- the parts -------------------------------------------------------------------------
// Every part: kSlot, kName (its scene value), kLabel (its part of ContactLaw::name()), kHist
// (history doubles per contact), kLens (whether it reads ContactIn::lens2), check() of its
// parameters (one-line vc::Error), derive() of its constants into the law, a constructor
// from the law and its evaluation. Normal parts also give the time scale of the time step
// and the collision time of the guards. PartDefaults gives a part that keeps no history,
// reads no lens and has no parameters of its own.

struct PartDefaults {
  static constexpr int kHist = 0;
  static constexpr bool kLens = false;
  static void check(const LawParams&) {}
  static void derive(const LawParams&, ContactLaw&) {}
};

// A normal part also says where a contact begins and how large it is: kReaches (whether the
// surfaces interact before they touch) and reach(), the gap r_ij - (r_i + r_j) below which
// they do (the candidates' inner skin must exceed it: Engine::configure); contact_radius(),
// the radius a of the contact, which the tangential and damping terms read.
struct NormalDefaults : PartDefaults {
  static constexpr bool kReaches = false;  // a contact at first overlap only
  static constexpr double reach() { return 0.0; }
  /// Hertz's a = sqrt(R* delta).
  static double contact_radius(const ContactIn& c) { return std::sqrt(c.Rs * c.delta); }
};

struct HertzNormal : NormalDefaults {
  static constexpr Slot kSlot = Slot::Normal;
  static constexpr const char* kName = "hertz";
  static constexpr const char* kLabel = "hertz";
  static double time_scale(const ContactLaw&, double r_min, double rho, double young,
                           double poisson) {
    return rayleigh_time(r_min, rho, young, poisson);
  }
  static double collision_time(const ContactLaw& L, double mstar, double Rstar, double v) {
    return hertz_time(mstar, Rstar, L.E_star, v);
  }
  double kn43, sqrt_2E, c_damp;
  explicit HertzNormal(const ContactLaw& L) : kn43(L.kn43), sqrt_2E(L.sqrt_2E), c_damp(L.c_damp) {}
  /// Fn (clamped >= 0) at normal velocity vn; k_el = elastic Fn / delta; h: the part's
  /// history (none).
  inline double force(const ContactIn& c, double vn, double& k_el, double*) const {
    const double sq_sn_m = sqrt_2E * c.q;  // sqrt(Sn m*) = sqrt(2 E*) sqrt(a m*), Sn = 2 E* a
    k_el = kn43 * c.a;
    const double fn = k_el * c.delta - c_damp * sq_sn_m * vn;
    return fn > 0 ? fn : 0.0;
  }
};

struct HookeNormal : NormalDefaults {
  static constexpr Slot kSlot = Slot::Normal;
  static constexpr const char* kName = "hooke";
  static constexpr const char* kLabel = "hooke";
  static void check(const LawParams& p);
  static void derive(const LawParams& p, ContactLaw& L);
  static double time_scale(const ContactLaw& L, double r_min, double rho, double, double) {
    const double m = rho * 4.0 / 3.0 * 3.14159265358979323846 * r_min * r_min * r_min;
    return hooke_time(L, 0.5 * m);
  }
  static double collision_time(const ContactLaw& L, double mstar, double, double) {
    return hooke_time(L, mstar);
  }
  double kn, gn;
  explicit HookeNormal(const ContactLaw& L) : kn(L.kn), gn(L.gn) {}
  inline double force(const ContactIn& c, double vn, double& k_el, double*) const {
    k_el = kn;
    const double fn = kn * c.delta - gn * std::sqrt(c.ms) * vn;
    return fn > 0 ? fn : 0.0;
  }
};

struct MindlinTangential : PartDefaults {
  static constexpr Slot kSlot = Slot::Tangential;
  static constexpr const char* kName = "mindlin";
  static constexpr const char* kLabel = "+mindlin";
  static constexpr int kHist = 3;
  double kt8, gt8;
  explicit MindlinTangential(const ContactLaw& L) : kt8(L.kt8), gt8(L.c_damp * std::sqrt(L.kt8)) {}
  /// Adds Ft to o (and o.ft*); xi: the spring, updated in place.
  inline void force(const ContactIn& c, double vn, double fn, double mu, double* xi, double dt,
                    ContactOut& o) const {
    const double vtx = c.vx - vn * c.nx, vty = c.vy - vn * c.ny, vtz = c.vz - vn * c.nz;
    // integrate the spring, then keep it in the current tangent plane
    double sx = xi[0] + vtx * dt, sy = xi[1] + vty * dt, sz = xi[2] + vtz * dt;
    const double sn = sx * c.nx + sy * c.ny + sz * c.nz;
    sx -= sn * c.nx;
    sy -= sn * c.ny;
    sz -= sn * c.nz;
    const double kt = kt8 * c.a;  // St = 8 G* a
    const double gt = gt8 * c.q;  // 2 sqrt(5/6)|beta| sqrt(St m*) = c sqrt(8 G*) sqrt(a m*)
    const double fmax = mu * fn;
    const double s2 = sx * sx + sy * sy + sz * sz;
    // sliding: the spring alone is beyond the Coulomb limit; it is rescaled onto it and the
    // dashpot dropped. Otherwise spring + dashpot, capped at mu Fn with the spring kept.
    // Either way one norm decides the scale (one square root for both branches).
    const bool slide = kt * kt * s2 > fmax * fmax;
    const double g = slide ? 0.0 : gt;
    double ftx = -kt * sx - g * vtx, fty = -kt * sy - g * vty, ftz = -kt * sz - g * vtz;
    const double ft2 = ftx * ftx + fty * fty + ftz * ftz;  // = kt^2 s2 when sliding
    const bool capped = slide || ft2 > fmax * fmax;
    const double sc = capped && ft2 > 0 ? fmax / std::sqrt(ft2) : 1.0;
    ftx *= sc;
    fty *= sc;
    ftz *= sc;
    const double ss = slide ? sc : 1.0;  // the spring follows only when sliding
    sx *= ss;
    sy *= ss;
    sz *= ss;
    xi[0] = sx;
    xi[1] = sy;
    xi[2] = sz;
    o.ftx = ftx;
    o.fty = fty;
    o.ftz = ftz;
    o.fx += ftx;
    o.fy += fty;
    o.fz += ftz;
  }
};

struct NoTangential : PartDefaults {
  static constexpr Slot kSlot = Slot::Tangential;
  static constexpr const char* kName = "none";
  static constexpr const char* kLabel = "+frictionless";
  explicit NoTangential(const ContactLaw&) {}
  inline void force(const ContactIn&, double, double, double, double*, double, ContactOut&) const {}
};

struct NoRolling : PartDefaults {
  static constexpr Slot kSlot = Slot::Rolling;
  static constexpr const char* kName = "none";
  static constexpr const char* kLabel = "";
  explicit NoRolling(const ContactLaw&) {}
  inline void torque(const ContactIn&, double, double, double*, double, ContactOut&) const {}
};

struct EpsdRolling : PartDefaults {
  static constexpr Slot kSlot = Slot::Rolling;
  static constexpr const char* kName = "epsd";
  static constexpr const char* kLabel = "+epsd";
  static constexpr int kHist = 3;
  static void check(const LawParams& p);
  static void derive(const LawParams& p, ContactLaw& L) { L.mu_r = p.rolling_friction; }
  double mu_r;
  explicit EpsdRolling(const ContactLaw& L) : mu_r(L.mu_r) {}
  inline void torque(const ContactIn& c, double fn, double k_el, double* m, double dt,
                     ContactOut& o) const {
    // rolling part of the relative angular velocity (twisting about n removed)
    const double wn = c.wx * c.nx + c.wy * c.ny + c.wz * c.nz;
    const double rx = c.wx - wn * c.nx, ry = c.wy - wn * c.ny, rz = c.wz - wn * c.nz;
    const double kr = 2.25 * k_el * mu_r * mu_r * c.Rs * c.Rs;
    double mx = m[0] - kr * rx * dt, my = m[1] - kr * ry * dt, mz = m[2] - kr * rz * dt;
    const double mn = mx * c.nx + my * c.ny + mz * c.nz;  // keep it a rolling torque
    mx -= mn * c.nx;
    my -= mn * c.ny;
    mz -= mn * c.nz;
    const double mmax = mu_r * c.Rs * fn, m2 = mx * mx + my * my + mz * mz;
    const double sc = m2 > mmax * mmax ? mmax / std::sqrt(m2) : 1.0;  // plastic: capped
    mx *= sc;
    my *= sc;
    mz *= sc;
    m[0] = mx;
    m[1] = my;
    m[2] = mz;
    o.mx = mx;
    o.my = my;
    o.mz = mz;
  }
};

struct NoCohesion : PartDefaults {
  static constexpr Slot kSlot = Slot::Cohesion;
  static constexpr const char* kName = "none";
  static constexpr const char* kLabel = "";
  static constexpr bool kAttracts = false;
  explicit NoCohesion(const ContactLaw&) {}
  inline double force(const ContactIn&, double*) const { return 0.0; }
};

struct SjkrCohesion : PartDefaults {
  static constexpr Slot kSlot = Slot::Cohesion;
  static constexpr const char* kName = "sjkr";
  static constexpr const char* kLabel = "+sjkr";
  static constexpr bool kLens = true;
  static constexpr bool kAttracts = true;
  static void check(const LawParams& p);
  static void derive(const LawParams& p, ContactLaw& L) { L.k_c = p.cohesion_energy_density; }
  double pi_kc;
  explicit SjkrCohesion(const ContactLaw& L) : pi_kc(3.14159265358979323846 * L.k_c) {}
  /// The attractive normal force -k_c A (< 0), A = pi lens2.
  inline double force(const ContactIn& c, double*) const { return -pi_kc * c.lens2; }
};

// --- the lists of parts, and the dispatch generated from them --------------------------

template <class... P>
struct Parts {
  static constexpr int size = int(sizeof...(P));
};
using NormalParts = Parts<HertzNormal, HookeNormal>;
using TangentialParts = Parts<MindlinTangential, NoTangential>;
using RollingParts = Parts<NoRolling, EpsdRolling>;
using CohesionParts = Parts<NoCohesion, SjkrCohesion>;

template <Slot S>
struct SlotParts;
template <>
struct SlotParts<Slot::Normal> {
  using type = NormalParts;
};
template <>
struct SlotParts<Slot::Tangential> {
  using type = TangentialParts;
};
template <>
struct SlotParts<Slot::Rolling> {
  using type = RollingParts;
};
template <>
struct SlotParts<Slot::Cohesion> {
  using type = CohesionParts;
};

template <class T>
struct Tag {
  using type = T;
};

/// The index of part P in list L.
template <class P, class... Q>
constexpr int index_in(Parts<Q...>) {
  int i = 0, found = -1;
  ((std::is_same<P, Q>::value ? (found = i, ++i) : ++i), ...);
  return found;
}
template <class P>
constexpr int part_index() {
  return index_in<P>(typename SlotParts<P::kSlot>::type{});
}

/// f(Tag<P>{}) for the part P at index i of list L; returns f's result.
template <class F, class P0, class... Q>
decltype(auto) with_part(Parts<P0, Q...>, int i, F&& f) {
  if constexpr (sizeof...(Q) == 0) {
    (void)i;
    return f(Tag<P0>{});
  } else {
    if (i == 0) return f(Tag<P0>{});
    return with_part(Parts<Q...>{}, i - 1, std::forward<F>(f));
  }
}

/// The index of the part named `name` in list L, or -1.
template <class... P>
int part_named(Parts<P...>, const std::string& name) {
  int i = 0, found = -1;
  ((name == P::kName ? (found = i, ++i) : ++i), ...);
  return found;
}
/// "hertz | hooke"
template <class... P>
std::string part_names(Parts<P...>) {
  std::string s;
  ((s += (s.empty() ? "" : " | ") + std::string(P::kName)), ...);
  return s;
}

template <class P>
bool ContactLaw::uses() const {
  const int slot[] = {normal, tangential, rolling, cohesion};
  return slot[int(P::kSlot)] == part_index<P>();
}

/// A law assembled from its parts. History per contact: [tangential | rolling].
template <class N, class T, class R, class C>
struct ContactModel {
  // the history of a contact, each part's at its offset: [normal | tangential | rolling |
  // cohesion]. Each part's is lab-frame 3-vectors, odd in the pair (a spring seen from the
  // partner is -xi): the rebuild flips, rotates (seam images) and carries them that way.
  static constexpr int kHist = N::kHist + T::kHist + R::kHist + C::kHist;
  static_assert(N::kHist % 3 == 0 && T::kHist % 3 == 0 && R::kHist % 3 == 0 && C::kHist % 3 == 0,
                "a part's history: 3-vectors (Engine::rebuild carries them as such)");
  static constexpr int kAtT = N::kHist, kAtR = kAtT + T::kHist, kAtC = kAtR + R::kHist;
  static constexpr bool kTangential = T::kHist > 0;
  static constexpr bool kRolling = R::kHist > 0;
  static constexpr bool kLens = N::kLens || T::kLens || R::kLens || C::kLens;
  static constexpr bool kReaches = N::kReaches;
  /// The geometry of one contact that its parts share: the contact radius a (the normal
  /// part's) and sqrt(a m*).
  static void geometry(ContactIn& c) {
    c.a = N::contact_radius(c);
    c.q = std::sqrt(c.a * c.ms);
  }
  N normal;
  T tangential;
  R rolling;
  C cohesion;
  explicit ContactModel(const ContactLaw& L) : normal(L), tangential(L), rolling(L), cohesion(L) {}
  /// One contact: mu is the sliding friction of this pair (particle or wall); h its history.
  inline ContactOut eval(const ContactIn& c, double mu, double* h, double dt) const {
    ContactOut o;
    o.vn = c.vx * c.nx + c.vy * c.ny + c.vz * c.nz;
    double k_el;
    double fn = normal.force(c, o.vn, k_el, h);
    // the caps of friction and rolling see the magnitude of the whole normal force
    double fcap = fn;
    if constexpr (C::kAttracts) {
      fn += cohesion.force(c, h + kAtC);
      fcap = std::fabs(fn);
    }
    o.fn = fn;
    o.fx = fn * c.nx;
    o.fy = fn * c.ny;
    o.fz = fn * c.nz;
    o.ftx = o.fty = o.ftz = 0;
    o.mx = o.my = o.mz = 0;
    tangential.force(c, o.vn, fcap, mu, h + kAtT, dt, o);
    rolling.torque(c, fcap, k_el, h + kAtR, dt, o);
    return o;
  }
};

/// f(Tag<ContactModel<...>>{}) for the law's parts, with the tangential part `tangential`
/// and the rolling part `rolling` (indices into their lists: the engine switches off a part
/// that exerts nothing). Every combination of the lists is instantiated.
template <class F>
decltype(auto) with_model(const ContactLaw& L, int tangential, int rolling, F&& f) {
  return with_part(NormalParts{}, L.normal, [&](auto n) -> decltype(auto) {
    return with_part(TangentialParts{}, tangential, [&](auto t) -> decltype(auto) {
      return with_part(RollingParts{}, rolling, [&](auto r) -> decltype(auto) {
        return with_part(CohesionParts{}, L.cohesion, [&](auto c) -> decltype(auto) {
          return f(Tag<ContactModel<typename decltype(n)::type, typename decltype(t)::type,
                                    typename decltype(r)::type, typename decltype(c)::type>>{});
        });
      });
    });
  });
}

/// Rayleigh time of a sphere of radius R: pi R sqrt(rho/G) / (0.1631 nu + 0.8766),
/// G = Y / (2 (1 + nu)).
inline double rayleigh_time(double R, double rho, double young, double poisson) {
  const double G = young / (2.0 * (1.0 + poisson));
  return 3.14159265358979323846 * R * std::sqrt(rho / G) / (0.1631 * poisson + 0.8766);
}

/// Hertz collision time of an elastic impact at normal speed v:
/// t_c = 2.87 (m*^2 / (R* E*^2 v))^(1/5).
inline double hertz_time(double mstar, double Rstar, double E_star, double v) {
  return 2.87 * std::pow(mstar * mstar / (Rstar * E_star * E_star * v), 0.2);
}

/// Peak overlap of an elastic Hertz impact: (15 m* v^2 / (16 E* sqrt(R*)))^(2/5).
inline double hertz_peak_overlap(double mstar, double Rstar, double E_star, double v) {
  return std::pow(15.0 * mstar * v * v / (16.0 * E_star * std::sqrt(Rstar)), 0.4);
}

/// Damped contact time of the Hooke law: pi / sqrt(kn/m* - (gamma_n / 2 m*)^2).
inline double hooke_time(const ContactLaw& L, double mstar) {
  const double g = L.gn * std::sqrt(mstar);
  return 3.14159265358979323846 / std::sqrt(L.kn / mstar - g * g / (4 * mstar * mstar));
}

}  // namespace vc::sim
