// Native CPU root finder of proprotor_jax.bemt: the inflow angle phi* of every station in one
// call (an XLA FFI target). Values only: the solver differentiates through the implicit
// function theorem with the JAX residual (root.py), never through this code.
//
// It follows root.py step by step, with the residual of residual.py in double precision:
//   1. bracket: CCBlade.jl's quadrant search plan (order, valid slots, backward flags), each
//      slot sampled on `bracket_points` equally spaced angles, the first sign change wins;
//      the sampled angle of least |R| is the fallback of a station without one;
//   2. subdivide the bracket into `subdivisions` equal parts, keep the first sign change;
//   3. refine with Brent's method (inverse quadratic / secant / bisection) to round-off,
//      the stations of a block in lockstep (see Brent below),
//      at most `iterations` steps. root.py uses safeguarded Newton here: both converge to the
//      same root of the bracket, to round-off.
// The residual (see residual.py for the formulas and their sources): the polar lookup (Akima
// cubics in alpha per Reynolds row, across rows in log10 Re by PCHIP of the rows' values or,
// with tensor = 1, the cubic Hermite of the rows' values and Re slopes, clamped), the optional
// turbine mirror, skin-friction factor on cd and Prandtl-Glauert divisor on cl (both
// precomputed per station by the caller), Prandtl tip/hub loss, momentum/Buhl inductions,
// hover and parked forms and singular states (R = 1).
//
// Layout (row-major, float64):
//   stations (n, 11): r, chord, theta (twist + pitch), vx, vy, reynolds, cd_factor,
//                     pg_divisor, tip_coefficient (B/2 (R_tip/r - 1)),
//                     hub_coefficient (B/2 (r/R_hub - 1)), has_hub (0 or 1)
//   alpha (na,) [rad]; coefficients (na - 1, n_re, 4, 2) (interval, row, power, cl|cd);
//   log10_reynolds (n_re,); slope_coefficients (na - 1, n_re, 4, 2): the alpha-cubics of
//   d(cl, cd)/dlog10 Re (read only with tensor = 1)
//   result (n, 2): phi [rad], found (1.0 bracket found, 0.0 not)
// Attributes: num_blades, turbine (0/1), tip_mode (0 none, 1 tip, 2 tip and hub),
//   bracket_points, subdivisions, iterations, threads (used for batches of >= 256 stations),
//   tensor (0: PCHIP across the Reynolds rows, 1: the "tensor" rule).
//
// Built at first use by proprotor_jax/native_build.py (same flags as the Biot-Savart kernel:
// IEEE arithmetic, no fast-math).

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <thread>
#include <vector>

#include "xla/ffi/api/ffi.h"

namespace ffi = xla::ffi;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kZeroSpeed = 1e-6;  // residual.ZERO_SPEED
constexpr double kSingular = 1e-6;   // residual.SINGULAR
constexpr double kEps = 1e-6;        // root.EPS
constexpr int kColumns = 11;

inline double sign(double x) { return static_cast<double>((x > 0) - (x < 0)); }

struct PolarTable {
  const double* alpha;
  int64_t na;
  const double* coef;  // (na - 1, nre, 4, 2)
  int64_t nre;
  const double* logre;
  // (na - 1, nre, 4, 2) alpha-cubics of the Re slopes at the alpha nodes (the "tensor" rule
  // between Reynolds rows, airfoil.Polar), or nullptr: PCHIP across the rows' values
  const double* slope_coef;

  // searchsorted(x, q, side="right") - 1, clipped to [0, n - 2]
  static int64_t interval(const double* x, int64_t n, double q) {
    int64_t k = static_cast<int64_t>(std::upper_bound(x, x + n, q) - x) - 1;
    return std::min<int64_t>(std::max<int64_t>(k, 0), n - 2);
  }

  // (cl, cd) of Reynolds row `row` at angle a, interval k
  void row_values(int64_t k, int64_t row, double s, double* cl, double* cd) const {
    row_cubic(coef, k, row, s, cl, cd);
  }

  void row_cubic(const double* table, int64_t k, int64_t row, double s, double* cl, double* cd) const {
    const double* c = table + ((k * nre + row) * 4) * 2;
    *cl = c[0] + s * (c[2] + s * (c[4] + s * c[6]));
    *cd = c[1] + s * (c[3] + s * (c[5] + s * c[7]));
  }

  static double interior_slope(double h0, double h1, double m0, double m1) {
    const double w1 = 2.0 * h1 + h0, w2 = h1 + 2.0 * h0;
    if (!(sign(m0) == sign(m1) && m0 != 0.0 && m1 != 0.0)) return 0.0;
    const double inv = (w1 / m0 + w2 / m1) / (w1 + w2);
    return 1.0 / inv;
  }

  static double edge_slope(double h0, double h1, double m0, double m1) {
    double d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1);
    if (sign(d) != sign(m0)) d = 0.0;
    if (sign(m0) != sign(m1) && std::fabs(d) > 3.0 * std::fabs(m0)) d = 3.0 * m0;
    return d;
  }

  // PCHIP slope at knot i of the values y (indexed by row, only rows lo..hi are filled)
  double slope(const double* y, int64_t i) const {
    const int64_t n = nre;
    auto h = [&](int64_t a) { return logre[a + 1] - logre[a]; };
    auto m = [&](int64_t a) { return (y[a + 1] - y[a]) / h(a); };
    if (n == 2) return m(0);
    if (i == 0) return edge_slope(h(0), h(1), m(0), m(1));
    if (i == n - 1) return edge_slope(h(n - 2), h(n - 3), m(n - 2), m(n - 3));
    return interior_slope(h(i - 1), h(i), m(i - 1), m(i));
  }

  // The Reynolds part of a lookup, fixed per station (Re does not depend on phi): the
  // interval j in log10 Re (clamped), the rows lo..hi its PCHIP slopes need and the Hermite
  // basis at the query
  struct ReynoldsWindow {
    int64_t j = 0, lo = 0, hi = 0;
    double hh = 0, h00 = 0, h10 = 0, h01 = 0, h11 = 0;
  };

  ReynoldsWindow window(double re) const {
    ReynoldsWindow w;
    if (nre == 1) return w;
    double q = std::log10(std::max(re, 1.0));
    q = std::min(std::max(q, logre[0]), logre[nre - 1]);
    w.j = interval(logre, nre, q);
    w.lo = std::max<int64_t>(w.j - 1, 0);
    w.hi = std::min<int64_t>(w.j + 2, nre - 1);
    const double x0 = logre[w.j], x1 = logre[w.j + 1];
    w.hh = x1 - x0;
    const double t = (q - x0) / w.hh;
    w.h00 = (1 + 2 * t) * (1 - t) * (1 - t);
    w.h10 = t * (1 - t) * (1 - t);
    w.h01 = t * t * (3 - 2 * t);
    w.h11 = t * t * (t - 1);
    return w;
  }

  // interval() near a previous answer: successive angles of one station's search are close,
  // so a short walk from the last interval usually beats the binary search
  int64_t interval_from(int64_t* hint, double q) const {
    int64_t k = *hint;
    for (int step = 0; step < 4; ++step) {
      if (k > 0 && q < alpha[k]) {
        --k;
      } else if (k < na - 2 && q >= alpha[k + 1]) {
        ++k;
      } else {
        *hint = k;
        return k;
      }
    }
    *hint = interval(alpha, na, q);
    return *hint;
  }

  // Lift and drag coefficients at angle a [rad] and the Reynolds number of window w; *hint:
  // the station's last alpha interval (updated)
  void lookup(double a, const ReynoldsWindow& w, int64_t* hint, double* cl, double* cd) const {
    const int64_t k = interval_from(hint, a);
    const double s = a - alpha[k];
    if (nre == 1) {
      row_values(k, 0, s, cl, cd);
      return;
    }
    if (slope_coef != nullptr) {  // tensor rule: values and Re slopes of rows j, j + 1
      const int64_t j = w.j;
      double y0[2], y1[2], d0[2], d1[2];
      row_cubic(coef, k, j, s, &y0[0], &y0[1]);
      row_cubic(coef, k, j + 1, s, &y1[0], &y1[1]);
      row_cubic(slope_coef, k, j, s, &d0[0], &d0[1]);
      row_cubic(slope_coef, k, j + 1, s, &d1[0], &d1[1]);
      *cl = w.h00 * y0[0] + w.h10 * w.hh * d0[0] + w.h01 * y1[0] + w.h11 * w.hh * d1[0];
      *cd = w.h00 * y0[1] + w.h10 * w.hh * d0[1] + w.h01 * y1[1] + w.h11 * w.hh * d1[1];
      return;
    }
    double ycl[64], ycd[64];  // nre <= 64 (checked by the caller)
    for (int64_t r = w.lo; r <= w.hi; ++r) row_values(k, r, s, &ycl[r], &ycd[r]);
    const int64_t j = w.j;
    *cl = w.h00 * ycl[j] + w.h10 * w.hh * slope(ycl, j) + w.h01 * ycl[j + 1] + w.h11 * w.hh * slope(ycl, j + 1);
    *cd = w.h00 * ycd[j] + w.h10 * w.hh * slope(ycd, j) + w.h01 * ycd[j + 1] + w.h11 * w.hh * slope(ycd, j + 1);
  }
};

struct Station {
  double r, chord, theta, vx, vy, re, cd_factor, pg_divisor, tip_c, hub_c;
  bool has_hub;
  PolarTable::ReynoldsWindow re_window;
  double sigma;
  mutable int64_t alpha_hint;  // last alpha interval of this station's lookups
};

struct Model {
  PolarTable polar;
  int64_t num_blades;
  bool turbine;
  int64_t tip_mode;

  static double prandtl(double f) { return (2.0 / kPi) * std::acos(std::exp(-f)); }

  double residual(const Station& st, double phi) const {
    const double sigma = st.sigma;
    const double sphi = std::sin(phi), cphi = std::cos(phi);
    const double alpha = st.theta - phi;
    double cl, cd;
    if (turbine) {
      polar.lookup(-alpha, st.re_window, &st.alpha_hint, &cl, &cd);
      cl = -cl;
    } else {
      polar.lookup(alpha, st.re_window, &st.alpha_hint, &cl, &cd);
    }
    cd = cd * st.cd_factor;
    cl = cl / st.pg_divisor;
    const double cn = cl * cphi - cd * sphi;
    const double ct = cl * sphi + cd * cphi;
    double F = 1.0;
    if (tip_mode != 0) {
      const double abs_s = std::fabs(sphi);
      F = prandtl(st.tip_c / abs_s);
      if (tip_mode == 2) F = F * (st.has_hub ? prandtl(st.hub_c / abs_s) : 1.0);
    }
    const double k = cn * sigma / (4.0 * F * sphi * sphi);
    const double kp = ct * sigma / (4.0 * F * sphi * cphi);
    const bool hover = std::fabs(st.vx) <= kZeroSpeed;
    const bool parked = std::fabs(st.vy) <= kZeroSpeed && !hover;
    if (hover) return sign(phi) - k;
    if (parked) return sign(st.vx) + kp;
    const double kk = phi < 0 ? -k : k;
    const bool sing_k = std::fabs(kk - 1.0) <= kSingular;
    double a;
    if (kk >= -2.0 / 3.0) {
      a = kk / (sing_k ? 1.0 : 1.0 - kk);
    } else {  // Buhl's empirical region, F = 1 in the fit
      const double g1 = 2.0 * kk + 1.0 / 9.0, g2 = -2.0 * kk - 1.0 / 3.0, g3 = -2.0 * kk - 7.0 / 9.0;
      a = (g1 + std::sqrt(g2)) / g3;
    }
    const double kpp = st.vx < 0 ? -kp : kp;
    const bool sing_kp = std::fabs(kpp + 1.0) <= kSingular;
    if (sing_k || sing_kp) return 1.0;
    const double ap = kpp / (1.0 + kpp);
    return sphi / (1.0 + a) - (st.vx / st.vy) * cphi / (1.0 - ap);
  }
};

// root.search_plan: quadrant order per slot (-1 unused) and backward flags
const int kNormal[4][4] = {{0, 1, 2, 3}, {1, 0, 3, 2}, {2, 3, 0, 1}, {3, 2, 1, 0}};
// hover's case index is on (Vy, theta): (-, +) searches Q3, Q4 and (+, -) Q2, Q1 (CCBlade.jl)
const int kHover[4][4] = {{0, 1, -1, -1}, {2, 3, -1, -1}, {1, 0, -1, -1}, {3, 2, -1, -1}};
const int kParked[4][4] = {{0, 2, -1, -1}, {1, 3, -1, -1}, {2, 0, -1, -1}, {3, 1, -1, -1}};

int case_index(bool first_pos, bool second_pos, bool first_neg, bool second_neg) {
  if (first_pos && second_pos) return 0;
  if (first_neg && second_pos) return 1;
  if (first_pos && second_neg) return 2;
  return 3;
}

// Brent's method (inverse quadratic / secant / bisection) as a resumable state, so that a
// block of stations can advance in lockstep: one residual per station per round, evaluated in
// a separate loop. The residual is a long dependent chain (sin, cos, acos, exp); one station
// alone waits on it at every step (~350 ns), while the independent residuals of a block
// overlap in the CPU's pipeline (~50 ns each). The arithmetic per station is unchanged.
struct Brent {
  double a, fa, b, fb, c, fc, d, e;
  bool done;

  Brent(double a0, double fa0, double b0, double fb0)
      : a(a0), fa(fa0), b(b0), fb(fb0), c(b0), fc(fb0), d(b0 - a0), e(b0 - a0), done(false) {}

  // One step up to the next trial point b (whose residual the caller sets into fb); false
  // when b has converged (then b is the root and no residual is needed).
  bool advance() {
    if ((fb > 0 && fc > 0) || (fb < 0 && fc < 0)) {
      c = a;
      fc = fa;
      d = b - a;
      e = d;
    }
    if (std::fabs(fc) < std::fabs(fb)) {
      a = b; b = c; c = a;
      fa = fb; fb = fc; fc = fa;
    }
    const double tol = 2.0 * DBL_EPSILON * std::fabs(b);
    const double xm = 0.5 * (c - b);
    if (std::fabs(xm) <= tol || fb == 0.0) return false;
    if (std::fabs(e) >= tol && std::fabs(fa) > std::fabs(fb)) {
      const double s = fb / fa;
      double p, q;
      if (a == c) {
        p = 2.0 * xm * s;
        q = 1.0 - s;
      } else {
        const double qa = fa / fc, r = fb / fc;
        p = s * (2.0 * xm * qa * (qa - r) - (b - a) * (r - 1.0));
        q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
      }
      if (p > 0) q = -q;
      p = std::fabs(p);
      const double min1 = 3.0 * xm * q - std::fabs(tol * q), min2 = std::fabs(e * q);
      if (2.0 * p < std::min(min1, min2)) {
        e = d;
        d = p / q;
      } else {
        d = xm;
        e = d;
      }
    } else {
      d = xm;
      e = d;
    }
    a = b;
    fa = fb;
    b += std::fabs(d) > tol ? d : std::copysign(tol, xm);
    return true;
  }
};

// Brackets (and their subdivision) of one station: true with [xa, xb], fa fb < 0, or false
// with the fallback angle in *x_best.
bool bracket_station(const Model& model, const Station& st, int64_t points, int64_t subdivisions,
                     double* xa_out, double* fa_out, double* xb_out, double* fb_out,
                     double* x_best_out) {
  const double quadrants[4][2] = {{kEps, kPi / 2}, {-kPi / 2, -kEps}, {kPi / 2, kPi - kEps},
                                  {-kPi + kEps, -kPi / 2}};
  const bool hover = std::fabs(st.vx) <= kZeroSpeed;
  const bool parked = std::fabs(st.vy) <= kZeroSpeed && !hover;
  const int* order;
  if (hover) {
    order = kHover[case_index(st.vy > 0, st.theta > 0, st.vy < 0, st.theta < 0)];
  } else if (parked) {
    const bool small = std::fabs(st.theta) < kPi / 2, large = std::fabs(st.theta) > kPi / 2;
    order = kParked[case_index(st.vx > 0, small, st.vx < 0, large)];
  } else {
    order = kNormal[case_index(st.vx > 0, st.vy > 0, st.vx < 0, st.vy < 0)];
  }
  bool found = false;
  double xa = 0, fa = 0, xb = 0, fb = 0, x_best = 0, f_best = INFINITY;
  double grid[1024], f[1024];  // points <= 1024 (checked by the caller)
  for (int slot = 0; slot < 4 && !found; ++slot) {
    const int q = order[slot];
    if (q < 0) break;  // the valid slots are a prefix of the plan
    const bool backward = parked ? (q == 0) : (q == 1 || q == 3);
    const double lo = quadrants[q][0], hi = quadrants[q][1];
    // samples in search order, stopping at the first sign change (root.py evaluates the
    // whole slot at once; only its first sign change and, without one, its least |R| count)
    int64_t evaluated = 0;
    for (int64_t i = 0; i < points && !found; ++i) {
      const double t = static_cast<double>(i) / static_cast<double>(points - 1);
      grid[i] = backward ? hi - (hi - lo) * t : lo + (hi - lo) * t;
      f[i] = model.residual(st, grid[i]);
      evaluated = i + 1;
      if (i > 0 && f[i - 1] * f[i] < 0) {
        found = true;
        xa = grid[i - 1]; fa = f[i - 1]; xb = grid[i]; fb = f[i];
      }
    }
    if (found) break;
    int64_t j = 0;  // first least |R| of the slot (the fallback of a station without bracket)
    for (int64_t i = 1; i < evaluated; ++i)
      if (std::fabs(f[i]) < std::fabs(f[j])) j = i;
    if (std::fabs(f[j]) < f_best) {
      f_best = std::fabs(f[j]);
      x_best = grid[j];
    }
  }
  if (!found) {
    *x_best_out = x_best;
    return false;
  }
  if (subdivisions >= 2) {
    double xl = xa, fl = fa;
    for (int64_t i = 1; i <= subdivisions; ++i) {
      double xr, fr;
      if (i == subdivisions) {
        xr = xb;
        fr = fb;
      } else {
        xr = xa + (xb - xa) * (static_cast<double>(i) / static_cast<double>(subdivisions));
        fr = model.residual(st, xr);
      }
      if (fl * fr < 0) {
        xa = xl; fa = fl; xb = xr; fb = fr;
        break;
      }
      xl = xr;
      fl = fr;
    }
  }
  *xa_out = xa; *fa_out = fa; *xb_out = xb; *fb_out = fb;
  return true;
}

// Stations begin..end: brackets one by one, then Brent on all bracketed stations in lockstep
// (at most `iterations` residuals each, as a sequential Brent would take).
void solve_block(const Model& model, const double* s, int64_t begin, int64_t end,
                 int64_t points, int64_t subdivisions, int64_t iterations, double* out) {
  std::vector<Station> stations;
  std::vector<Brent> brent;
  std::vector<int64_t> index;  // station of each Brent state
  stations.reserve(end - begin);
  for (int64_t i = begin; i < end; ++i) {
    const double* row = s + i * kColumns;
    Station st{row[0], row[1], row[2], row[3], row[4], row[5],
               row[6], row[7], row[8], row[9], row[10] != 0.0, {}, 0.0, 0};
    st.re_window = model.polar.window(st.re);
    st.sigma = static_cast<double>(model.num_blades) * st.chord / (2.0 * kPi * st.r);
    stations.push_back(st);
    double xa, fa, xb, fb, x_best;
    if (bracket_station(model, stations.back(), points, subdivisions, &xa, &fa, &xb, &fb, &x_best)) {
      brent.emplace_back(xa, fa, xb, fb);
      index.push_back(i - begin);
      out[2 * i + 1] = 1.0;
    } else {
      out[2 * i] = x_best;
      out[2 * i + 1] = 0.0;
    }
  }
  int64_t active = static_cast<int64_t>(brent.size());
  for (int64_t it = 0; it < iterations && active > 0; ++it) {
    active = 0;
    for (auto& b : brent)
      if (!b.done && !(b.done = !b.advance())) ++active;
    for (size_t k = 0; k < brent.size(); ++k)
      if (!brent[k].done) brent[k].fb = model.residual(stations[index[k]], brent[k].b);
  }
  for (size_t k = 0; k < brent.size(); ++k) out[2 * (begin + index[k])] = brent[k].b;
}

ffi::Error SolveImpl(ffi::Buffer<ffi::F64> stations, ffi::Buffer<ffi::F64> alpha,
                     ffi::Buffer<ffi::F64> coefficients, ffi::Buffer<ffi::F64> log10_reynolds,
                     ffi::Buffer<ffi::F64> slope_coefficients, ffi::ResultBuffer<ffi::F64> result,
                     int64_t num_blades, int64_t turbine, int64_t tip_mode, int64_t bracket_points,
                     int64_t subdivisions, int64_t iterations, int64_t threads, int64_t tensor) {
  const auto sd = stations.dimensions();
  if (sd.size() != 2 || sd[1] != kColumns) return ffi::Error::InvalidArgument("stations must be (n, 11)");
  const int64_t n = sd[0], na = alpha.dimensions()[0], nre = log10_reynolds.dimensions()[0];
  const auto cd = coefficients.dimensions();
  if (cd.size() != 4 || cd[0] != na - 1 || cd[1] != nre || cd[2] != 4 || cd[3] != 2)
    return ffi::Error::InvalidArgument("coefficients must be (n_alpha - 1, n_re, 4, 2)");
  if (na < 2 || nre < 1 || nre > 64) return ffi::Error::InvalidArgument("polar table sizes out of range");
  if (tensor != 0) {
    const auto sc = slope_coefficients.dimensions();
    bool same = sc.size() == cd.size();
    for (size_t i = 0; same && i < cd.size(); ++i) same = sc[i] == cd[i];
    if (!same) return ffi::Error::InvalidArgument("slope_coefficients must have the shape of coefficients");
  }
  if (bracket_points < 2 || bracket_points > 1024)
    return ffi::Error::InvalidArgument("bracket_points must be in 2..1024");
  const double* slopes = (tensor != 0 && nre > 1) ? slope_coefficients.typed_data() : nullptr;
  Model model{{alpha.typed_data(), na, coefficients.typed_data(), nre, log10_reynolds.typed_data(), slopes},
              num_blades, turbine != 0, tip_mode};
  const double* s = stations.typed_data();
  double* out = result->typed_data();
  auto run = [&](int64_t begin, int64_t end) {
    // blocks of stations: enough independent residuals per Brent round to fill the pipeline,
    // few enough to stay in cache
    constexpr int64_t kBlock = 64;
    for (int64_t b = begin; b < end; b += kBlock)
      solve_block(model, s, b, std::min(end, b + kBlock), bracket_points, subdivisions,
                  iterations, out);
  };
  // stations are independent: batches (vmap over designs) split across threads; one rotor's
  // 20 stations (~40 us) stay on the calling thread, where a thread start would cost more
  const int64_t workers = std::min<int64_t>(std::max<int64_t>(threads, 1), n / 256 + 1);
  if (workers <= 1) {
    run(0, n);
  } else {
    std::vector<std::thread> pool;
    const int64_t chunk = (n + workers - 1) / workers;
    for (int64_t w = 1; w < workers; ++w)
      pool.emplace_back(run, std::min(n, w * chunk), std::min(n, (w + 1) * chunk));
    run(0, std::min(n, chunk));
    for (auto& t : pool) t.join();
  }
  return ffi::Error::Success();
}

}  // namespace

XLA_FFI_DEFINE_HANDLER_SYMBOL(ProprotorBemtSolve, SolveImpl,
                              ffi::Ffi::Bind()
                                  .Arg<ffi::Buffer<ffi::F64>>()
                                  .Arg<ffi::Buffer<ffi::F64>>()
                                  .Arg<ffi::Buffer<ffi::F64>>()
                                  .Arg<ffi::Buffer<ffi::F64>>()
                                  .Arg<ffi::Buffer<ffi::F64>>()
                                  .Ret<ffi::Buffer<ffi::F64>>()
                                  .Attr<int64_t>("num_blades")
                                  .Attr<int64_t>("turbine")
                                  .Attr<int64_t>("tip_mode")
                                  .Attr<int64_t>("bracket_points")
                                  .Attr<int64_t>("subdivisions")
                                  .Attr<int64_t>("iterations")
                                  .Attr<int64_t>("threads")
                                  .Attr<int64_t>("tensor"));
