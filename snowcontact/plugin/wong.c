// The Wong snow contact as a MuJoCo engine plugin: "snowcontact.wong".
//
// One instance per wheel track. Its passive `compute` adds the ground's force on each wheel of the track to
// qfrc_passive: the point tyre (vertical or along the surface normal) or the radial tyre's rays, and with torque
// drive the clipped traction, rolling and compaction resistance and the belly's drag along the track. Its
// `advance`, once per step after integration, records the contact's outputs at the new state, presses the ruts
// over the step just completed (the radial tyre: at its full evaluations, which a base spanning two steps skips
// at the first step's end) and runs the speed controller: the step loop of
// `snowcontact.multibody.stepping._python_steps`, in the same order and with the same arithmetic.
//
// An instance is bound one of two ways. Configured from MJCF (`<config>` keys naming its wheels, config.c),
// it binds itself: it samples the scene's own ground and owns its track, its rays and, in its plugin state,
// its ruts, so that any MuJoCo program runs the scene. Otherwise it knows nothing until snowcontact binds it
// (`SwBinding`, mirrored by ctypes in `snowcontact/multibody/plugin.py`): the sampled track, the tyre, the
// ruts and the drive are then arrays the Python side owns and moves in place with its moving track window.
// An unbound instance adds no force. Per-run values that change with
// the state (each wheel's outputs, the traction command, the last state's positions and sinkages, the
// controller's integral) live in the plugin state, so mj_resetData, mj_copyData and mujoco.rollout carry them.
//
// The arithmetic follows numpy's in `WongContact.evaluate` operation by operation: np.interp's bracket and
// formula, numpy's pairwise summation over the rays, the same order of every product and sum. Elementary
// functions (log, atan, Wright omega) may differ from numpy's and scipy's in the last bit. Build with
// -ffp-contract=off so that no product and sum are fused.

#include "wong.h"

int snowcontact_wong_binding_size(void) { return (int)sizeof(SwBinding); }
int snowcontact_wong_state_size(void) { return SW_STATE_SIZE; }
int snowcontact_wong_header_version(void) { return mjVERSION_HEADER; }

// ---------------------------------------------------------------------------------------------------------
// Arithmetic of numpy

// floor(v) for |v| < 2^63, inline: libm's floor is a call, and every ray's column looks up two grids.
static inline double round_down(double v) {
  double truncated = (double)(int64_t)v;
  return truncated > v ? truncated - 1.0 : truncated;
}

// np.interp's bracket: x[j] <= value < x[j + 1] inside the grid. The first guess takes the samples as evenly
// spaced, per_sample = 1 / (x[1] - x[0]) (a product, not a division: the walk after it makes j exact).
static int64_t bracket(const double* x, int64_t n, double per_sample, double value) {
  double guess = (value - x[0]) * per_sample;
  int64_t j = guess >= (double)(n - 2) ? n - 2 : (guess > 0.0 ? (int64_t)guess : 0);  // NaN: 0
  while (j > 0 && value < x[j]) j--;
  while (j < n - 2 && value >= x[j + 1]) j++;
  return j;
}

// np.interp at value with the bracket j, and in `gradient` its derivative there (TrackWindow.gradient).
static double interpolate_gradient(const double* x, const double* y, int64_t n, double value, int64_t j,
                                   double* gradient) {
  *gradient = 0.0;
  if (value <= x[0]) return y[0];
  if (value >= x[n - 1]) return y[n - 1];
  double slope = (y[j + 1] - y[j]) / (x[j + 1] - x[j]);
  double result = slope * (value - x[j]) + y[j];
  if (result != result) return y[j];  // numpy's fallback for a non-finite slope
  *gradient = slope;
  return result;
}

// np.interp at value with the bracket j.
static double interpolate(const double* x, const double* y, int64_t n, double value, int64_t j) {
  double gradient;
  return interpolate_gradient(x, y, n, value, j, &gradient);
}

static inline int64_t smaller_index(int64_t a, int64_t b) { return b < a ? b : a; }
static inline int64_t larger_index(int64_t a, int64_t b) { return b > a ? b : a; }

// numpy's sum of one block (eight running sums combined as a tree, then the tail) of each of `rows` arrays
// v[row * stride + (0, count)] where only [first, end) may differ from zero, into totals: each lane's sum in its
// order without adding the zeros (x + 0 is x; a zero's sign is lost, which sums_within's 0.0 + loses too).
static void block_sums_within(const double* v, int64_t stride, int rows, int64_t count, int64_t first, int64_t end,
                              double* totals) {
  if (first < 0) first = 0;
  if (end > count) end = count;
  for (int row = 0; row < rows; row++) totals[row] = 0.0;
  if (count < 8) {
    for (int row = 0; row < rows; row++) {
      for (int64_t i = first; i < end; i++) totals[row] += v[row * stride + i];
    }
    return;
  }
  double r[SW_SCRATCH_PER_RAY][8];
  for (int row = 0; row < rows; row++) {
    for (int k = 0; k < 8; k++) r[row][k] = 0.0;
  }
  int64_t blocked = count - count % 8;
  int64_t i = first, stop = smaller_index(end, blocked);  // i >= 0: its lane is i & 7
  for (; i < stop && (i & 7) != 0; i++) {
    for (int row = 0; row < rows; row++) r[row][i & 7] += v[row * stride + i];
  }
  for (; i + 8 <= stop; i += 8) {
    for (int row = 0; row < rows; row++) {
      for (int k = 0; k < 8; k++) r[row][k] += v[row * stride + i + k];
    }
  }
  for (; i < stop; i++) {
    for (int row = 0; row < rows; row++) r[row][i & 7] += v[row * stride + i];
  }
  for (int row = 0; row < rows; row++) {
    const double* lane = r[row];
    totals[row] = ((lane[0] + lane[1]) + (lane[2] + lane[3])) + ((lane[4] + lane[5]) + (lane[6] + lane[7]));
    for (int64_t j = larger_index(first, blocked); j < end; j++) totals[row] += v[row * stride + j];
  }
}

// numpy's pairwise sum (blocks, halves rounded down to eight) of each such array.
static void pairwise_within(const double* v, int64_t stride, int rows, int64_t count, int64_t first, int64_t end,
                            double* totals) {
  if (end <= 0 || first >= count || first >= end) {
    for (int row = 0; row < rows; row++) totals[row] = 0.0;
    return;
  }
  if (count <= SW_PAIRWISE_BLOCK) {
    block_sums_within(v, stride, rows, count, first, end, totals);
    return;
  }
  int64_t half = count / 2;
  half -= half % 8;
  double right[SW_SCRATCH_PER_RAY];
  pairwise_within(v, stride, rows, half, first, end, totals);
  pairwise_within(v + half, stride, rows, count - half, first - half, end - half, right);
  for (int row = 0; row < rows; row++) totals[row] += right[row];
}

// np.sum of each of `rows` (at most SW_SCRATCH_PER_RAY) arrays v[row * stride + (0, count)], only [first, end)
// of which may differ from zero: pairwise plus add's identity, one pass over them all.
static void sums_within(const double* v, int64_t stride, int rows, int64_t count, int64_t first, int64_t end,
                        double* totals) {
  pairwise_within(v, stride, rows, count, first, end, totals);
  for (int row = 0; row < rows; row++) totals[row] = 0.0 + totals[row];
}

// max and min of Python's builtins (and of numpy's for numbers): inline, unlike libm's fmax and fmin.
static inline double larger(double a, double b) { return b > a ? b : a; }
static inline double smaller(double a, double b) { return b < a ? b : a; }

// The real branch of the Wright omega function, w + log(w) = x: a first guess, then the iteration of Fritsch,
// Shafer and Crowley (fourth order: a residual r leaves an error of order r^4, so it stops once r < 1e-5). The
// guess: below x = -2.5 Lambert W's series in e^x to its fifth term; up to x = 1 a rational function fitted to
// w there (residual under 1.6e-5: one iteration, one logarithm, for 99 % of x in [-6, 1), where the contact's
// laws mostly are); above, the asymptote.
static double wright_omega(double x) {
  if (!(x > -36.0)) return x != x ? x : exp(x);  // w = e^(x - w): e^x to the last bit
  if (x > 1e15) return x - log(x);
  double w;
  if (x < -2.5) {
    double t = exp(x);
    w = t * (1.0 - t * (1.0 - t * (1.5 - t * (8.0 / 3.0 - t * (125.0 / 24.0)))));
  } else if (x < 1.0) {
    double above = 0.5671438684129502 +
                   x * (0.38818050029724205 + x * (0.11683720447288087 + x * (0.01805457569569808 +
                                                                             x * 0.0011859049203251004)));
    double below = 1.0 + x * (0.04633944218626639 + x * (0.046535840687679485 - x * 0.001481674299491171));
    w = above / below;
  } else {
    double l = log(x);
    w = x - l + l / x;
  }
  for (int i = 0; i < 6; i++) {
    double r = x - w - log(w);
    double wp1 = 1.0 + w;
    double q = 2.0 * wp1 * (wp1 + 2.0 * r / 3.0);
    w = w * (1.0 + r / wp1 * (q - r) / (q - 2.0 * r));
    if (fabs(r) < 1e-5) break;
  }
  return w;
}

// ---------------------------------------------------------------------------------------------------------
// The law

// The rut at x (RutMemory.sinkage_at_m), and in `gradient` its d/dx there (RutMemory.gradient_at_m).
static double rut_gradient_at(const SwBinding* b, const double* nodes, double x, double* gradient) {
  *gradient = 0.0;
  if (b->rut_nodes == 0) return 0.0;
  double position = (x - b->rut_start) / b->rut_spacing;
  double node = round_down(position);
  int64_t index = (int64_t)node - b->rut_first;
  if (index >= 0 && index < b->rut_nodes - 1) {
    double fraction = position - node;
    *gradient = (nodes[index + 1] - nodes[index]) / b->rut_spacing;
    return (1.0 - fraction) * nodes[index] + fraction * nodes[index + 1];
  }
  return 0.0;
}

static double rut_at(const SwBinding* b, const double* nodes, double x) {
  double gradient;
  return rut_gradient_at(b, nodes, x, &gradient);
}

// A derivative along the wheel's motion in x and in z.
typedef struct {
  double x, z;
} Motion;

// The derivatives of a ray's inputs (tire.RayMotion): its overlap, its incidence g, and at its column
// z_w, kappa, ln(kappa z_w) and the rut.
typedef struct {
  Motion overlap, incidence, max_sinkage, kappa, log_term, rut;
} RayMotion;

typedef struct {
  double fx, fz, sinkage, along;
  double law_t;  // the square-root law's root (NAN: not solved), whence the next rays' first guesses
  Motion d_fz;  // with a RayMotion: d fz along the wheel's motion
} Ray;

// tire.square_root_ray_law: t = ln(r / z_w) where H(t) = K (s - sqrt(c0)) + a P_w t = 0, s^2 = c0 + (overlap +
// z_w (e^t - 1)) / g, for a ray in the snow. H increases with t; Halley's steps, bisecting the bracket
// [max(low, bottom), top] (all of [low, 0] but for strips_law's pieces) where a step would leave it (an
// independent solver from the reference's). The first guess is `guess` (extrapolated from the neighbouring rays'
// roots) where it lies in the bracket, else the two springs in series; a step under 1e-5 of t where H is nearly
// straight over it is the last (Halley's error after it is of order the step's cube times H's curvature: the
// sinkage to about 1e-15 of z_w; near the square root's onset H bends sharply, and a small c0 would leave 1e-11
// there without the second condition).
// tire.root_gain: sqrt(e + c0) - sqrt(c0) without their cancellation, given both roots.
static inline double root_gain(double shortening, double root, double root_onset) {
  return shortening / (root + root_onset);
}

static double square_root_law(double overlap, double incidence, double axial_rate, double strength,
                              double max_sinkage, double onset, double guess, double top, double bottom) {
  double rigid_shortening = overlap / incidence, root_onset = sqrt(onset);
  double rigid = axial_rate * root_gain(rigid_shortening, sqrt(rigid_shortening + onset), root_onset);  // H(0)
  double low = -rigid / strength - 1.0;
  double snow = INFINITY;  // the column under a rigid ray
  if (overlap < max_sinkage) {
    double no_shortening = log1p(-overlap / max_sinkage);  // t where the ray is not shortened
    low = larger(low, no_shortening);
    snow = -strength * no_shortening;
  }
  low = larger(low, bottom);
  double high = top, t = -(isinf(snow) ? rigid : rigid * snow / (rigid + snow)) / strength;
  if (guess > low && guess < high) t = guess;
  if (!(t > low && t < high)) t = 0.5 * (low + high);
  // The step's divisions and square roots are its cost: each is taken once.
  double per_incidence = 1.0 / incidence;
  for (int i = 0; i < 200; i++) {
    double grown = expm1(t);
    double shortening = larger(overlap + max_sinkage * grown, 0.0) * per_incidence;
    double s = sqrt(onset + shortening), per_s = 1.0 / s;
    double h = axial_rate * root_gain(shortening, s, root_onset) + strength * t;
    if (h > 0.0) high = t;
    else low = t;
    double pace = max_sinkage * (grown + 1.0) * per_incidence;  // de/dt
    double spring = 0.5 * axial_rate * pace * per_s;             // K de/dt / (2 s)
    double slope = spring + strength;
    double bend = spring * (1.0 - 0.5 * pace * per_s * per_s);
    double next = t - 2.0 * h * slope / (2.0 * slope * slope - h * bend);
    // At the rounding of its terms h says no more: the step from there is the root, inside the bracket.
    if (fabs(h) <= 16.0 * DBL_EPSILON * (axial_rate * s + strength * fabs(t))) {
      return next > low && next < high ? next : t;
    }
    if (!(next > low && next < high)) next = 0.5 * (low + high);
    else if (fabs(next - t) <= 1e-5 * fabs(next) && fabs(bend * (next - t)) <= 1e-5 * slope) return next;
    if (next == t) return t;
    t = next;
  }
  return t;
}

// Whether the square-root law's column stands on a rut 0 < rut < z_w (the law's sinkage less than the rut's)
// without solving the law: H, increasing in t, is negative at the rut's t = ln(1 - rut / z_w), where the
// ray's force over a P_w, F, falls short of -ln(1 - x), x = rut / z_w; x <= -ln(1 - x) <= x / (1 - x) decide
// most rays without the logarithm. Half the loaded rays of a wheel on plastic snow stand on the rut its front
// rays pressed or the wheel ahead left.
static int stands_on_rut(double overlap, double incidence, double axial_rate, double strength, double max_sinkage,
                         double onset, double rut) {
  if (!(rut > 0.0 && rut < max_sinkage)) return 0;
  if (overlap <= rut) return 1;  // the law never sinks deeper than the ray reaches (bilateral rays only here)
  double shortening = (overlap - rut) / incidence;  // that of H at the rut's t, overlap + z_w (e^t - 1) = overlap - rut
  double force = axial_rate * root_gain(shortening, sqrt(onset + shortening), sqrt(onset)) / strength;
  double x = rut / max_sinkage;
  if (force < x) return 1;
  if (force >= x / (1.0 - x)) return 0;
  return force < -log1p(-x);
}

// The strips under a square-root ray's column on a snow field (tire.strips_ray_law): each one's level there and
// its derivative along the wheel's motion.
typedef struct {
  int64_t count;
  double level[SW_MAX_STRIPS];
  Motion motion[SW_MAX_STRIPS];
} Strips;

// tire.strips_ray_law's H_f(t) of one ray.
static double strips_balance(double t, double share, double overlap, double per_incidence, double axial_rate,
                             double strength, double max_sinkage, double onset) {
  double shortening = larger(overlap + max_sinkage * expm1(t), 0.0) * per_incidence;
  return axial_rate * root_gain(shortening, sqrt(shortening + onset), sqrt(onset)) + share * strength * t;
}

// tire.strips_ray_law for one ray in the snow: the column's sinkage, in `t` an interior root (NAN: held by a
// level), in `share` the strips carrying it and in `holder` the strip whose level holds it (-1: none).
static double strips_law(const Strips* strips, double overlap, double incidence, double axial_rate,
                         double strength, double max_sinkage, double onset, double guess, double* t,
                         double* share, int64_t* holder) {
  int64_t n = strips->count, order[SW_MAX_STRIPS];
  double level[SW_MAX_STRIPS];
  for (int64_t j = 0; j < n; j++) {  // a stable insertion sort of the levels, each at most z_w
    double value = smaller(strips->level[j], max_sinkage);
    int64_t k = j;
    for (; k > 0 && level[k - 1] > value; k--) {
      level[k] = level[k - 1];
      order[k] = order[k - 1];
    }
    level[k] = value;
    order[k] = j;
  }
  double per_incidence = 1.0 / incidence;
  for (int64_t k = 0; k < n; k++) {
    int64_t last = k;  // the strips at this level or above it carry the piece below it
    while (last + 1 < n && level[last + 1] <= level[k]) last++;
    double f = (double)(last + 1) / (double)n;
    double top = log1p(-level[k] / max_sinkage);
    double bottom = k + 1 < n ? log1p(-level[k + 1] / max_sinkage) : -INFINITY;
    if (isfinite(bottom) &&
        strips_balance(bottom, f, overlap, per_incidence, axial_rate, strength, max_sinkage, onset) > 0.0) {
      continue;  // the column passes this piece
    }
    *share = f;
    if (strips_balance(top, f, overlap, per_incidence, axial_rate, strength, max_sinkage, onset) <= 0.0) {
      *t = NAN;
      *holder = order[k];
      return level[k];
    }
    *t = square_root_law(overlap, incidence, axial_rate, f * strength, max_sinkage, onset, guess, top, bottom);
    *holder = -1;
    return -max_sinkage * expm1(*t);
  }
  *t = NAN;  // no strips: not reached (count > 0)
  *share = 1.0;
  *holder = -1;
  return 0.0;
}

// tire._square_root_ray_forces for one ray; with `motion`, also its d fz along x and z; on a snow field over
// `strips` (else NULL).
static Ray square_root_ray(const SwBinding* b, double overlap, double cos_angle, double sin_angle, double incidence,
                           double stiffness, double area, double max_sinkage, double kappa, double rut,
                           const RayMotion* motion, double guess, const Strips* strips) {
  double onset = b->ray_onset_compression;
  double axial_rate = stiffness * cos_angle;
  double strength = area * b->tire_stiffness / b->contact_area / kappa;  // a P_w: kappa = k_u / (A_c P_w)
  int active = overlap > 0.0 && max_sinkage > 0.0;
  double t = 0.0, share = 1.0, sinkage;  // share: of the column's strips that carry it
  double grown = 0.0;                     // e^t - 1 (where a strip's level holds the column: not read)
  int on_level;
  Motion d_level = {0.0, 0.0};
  if (!strips && active && stands_on_rut(overlap, incidence, axial_rate, strength, max_sinkage, onset, rut)) {
    on_level = 1;  // the law's root is not needed: the rut holds the column
    sinkage = rut;
    active = 0;    // no root solved
    if (motion) d_level = motion->rut;
  } else if (!strips) {
    t = active ? square_root_law(overlap, incidence, axial_rate, strength, max_sinkage, onset, guess, 0.0,
                                 -INFINITY)
               : 0.0;
    grown = expm1(t);
    double law_sinkage = active ? -max_sinkage * grown : 0.0;
    on_level = rut > law_sinkage;
    sinkage = larger(law_sinkage, rut);
    if (motion) d_level = motion->rut;
  } else if (active) {
    int64_t holder;
    sinkage = strips_law(strips, overlap, incidence, axial_rate, strength, max_sinkage, onset, guess, &t, &share,
                         &holder);
    on_level = holder >= 0;
    if (on_level) {
      // The holding strip's level, or z_w where it is pressed through.
      if (motion) d_level = strips->level[holder] >= max_sinkage ? motion->max_sinkage : strips->motion[holder];
    } else {
      grown = expm1(t);
    }
  } else {
    sinkage = INFINITY;  // out of the snow: the column's top
    for (int64_t j = 0; j < strips->count; j++) sinkage = smaller(sinkage, smaller(strips->level[j], max_sinkage));
    on_level = 0;
  }
  // The radial tyre only pushes (models refuse it a bilateral contact): a ray that would lengthen is slack.
  double per_incidence = 1.0 / incidence;
  double free_shortening = (overlap - sinkage) * per_incidence;
  double shortening = larger(free_shortening, 0.0);
  double root = sqrt(onset + shortening);
  double gain = root_gain(shortening, root, sqrt(onset));
  Ray result;
  result.fz = axial_rate * gain;
  result.along = stiffness * gain;
  result.fx = -result.along * sin_angle;
  result.sinkage = sinkage;
  result.law_t = active ? t : NAN;
  result.d_fz.x = result.d_fz.z = 0.0;
  if (!motion || free_shortening < 0.0) return result;
  double rate = 0.5 * axial_rate / root * per_incidence;  // d fz / d overlap
  Motion d_sinkage = d_level;
  if (!on_level) {
    d_sinkage.x = d_sinkage.z = 0.0;
    if (active) {  // at the law's root: its shortening is the ray's
      double e_t = grown + 1.0;
      double carrying = share * strength;
      double per_slope = 1.0 / (rate * max_sinkage * e_t + carrying);
      double strength_per_kappa = carrying / kappa;
      double dt_x = -(rate * (motion->overlap.x + grown * motion->max_sinkage.x -
                                shortening * motion->incidence.x) - t * strength_per_kappa * motion->kappa.x) * per_slope;
      double dt_z = -(rate * (motion->overlap.z + grown * motion->max_sinkage.z -
                                shortening * motion->incidence.z) - t * strength_per_kappa * motion->kappa.z) * per_slope;
      d_sinkage.x = -grown * motion->max_sinkage.x - max_sinkage * e_t * dt_x;
      d_sinkage.z = -grown * motion->max_sinkage.z - max_sinkage * e_t * dt_z;
    }
  }
  result.d_fz.x = rate * (motion->overlap.x - d_sinkage.x - shortening * motion->incidence.x);
  result.d_fz.z = rate * (motion->overlap.z - d_sinkage.z - shortening * motion->incidence.z);
  return result;
}

// Whether the linear law's column stands on a rut deeper than the law's own sinkage, decided without Wright omega
// (with the law's `argument` y and `held` h = k (z_w - rut), k the ray's kappa): the law's depth below the surface,
// w(y) / k, passes the rut's z_w - rut where w(y) > h, that is where y > h + ln h (w inverts w + ln w, both
// increasing); h + 1 - 1/h <= h + ln h <= 2h - 1 decide most rays without the logarithm. The rear wheel on
// plastic snow stands on the front wheel's rut.
static int linear_stands_on_rut(double argument, double held, double rut) {
  if (!(rut > 0.0)) return 0;
  if (held <= 0.0) return 1;  // the rut at or below z_w: the law's sinkage is at most z_w
  if (argument > 2.0 * held - 1.0) return 1;
  if (held * (argument - held - 1.0) <= -1.0) return 0;
  return argument > held + log(held);
}

// tire.ray_forces for one ray; with `motion`, also its RayForces.d_fz_n along x and along z; the square-root law
// over a snow field's `strips` (else NULL; the linear law reads the rut, their mean).
static Ray ray(const SwBinding* b, double overlap, double cos_angle, double sin_angle, double slope,
               double stiffness, double area, double max_sinkage, double kappa, double log_term, double rut,
               const RayMotion* motion, double guess, const Strips* strips) {
  double incidence = larger(cos_angle + slope * sin_angle, b->min_incidence);
  if (b->square_root_rays) {
    return square_root_ray(b, overlap, cos_angle, sin_angle, incidence, stiffness, area, max_sinkage, kappa, rut,
                           motion, guess, strips);
  }
  double vertical_rate = stiffness * cos_angle / incidence;
  double sinkage = 0.0;
  int on_rut = 0;  // the column stands on the rut, deeper than the law's sinkage
  Motion d_law = {0.0, 0.0};  // of the law's sinkage: 0 while it is held at none
  Motion d_log_scale = {0.0, 0.0};
  if (motion) {
    d_log_scale.x = -motion->incidence.x / incidence;  // d ln(k_v) = -dg / g
    d_log_scale.z = -motion->incidence.z / incidence;
  }
  if (max_sinkage != 0.0) {  // bare ground (kappa 1, log term 0): the closed form gives no sinkage
    double depth = max_sinkage;
    if (overlap > 0.0) {
      double scale = (vertical_rate / b->tire_stiffness) * (b->contact_area / area);
      double ray_kappa = kappa * scale;
      double log_scale = scale == 1.0 ? 0.0 : log(scale);  // the point tyre's vertical ray: ln 1 = 0
      double argument = ray_kappa * (max_sinkage - overlap) + (log_term + log_scale);
      on_rut = linear_stands_on_rut(argument, ray_kappa * (max_sinkage - rut), rut);
      double omega = on_rut ? 0.0 : wright_omega(argument);
      double free_depth = omega / ray_kappa;
      depth = smaller(free_depth, max_sinkage);
      if (motion && !on_rut && !(max_sinkage < free_depth)) {
        // w' = w / (1 + w): the root's derivative without a second solve.
        double rate = omega / (1.0 + omega) / ray_kappa;
        double dk_x = motion->kappa.x * scale + ray_kappa * d_log_scale.x;
        double dk_z = motion->kappa.z * scale + ray_kappa * d_log_scale.z;
        double dy_x = dk_x * (max_sinkage - overlap) + ray_kappa * (motion->max_sinkage.x - motion->overlap.x) +
                      motion->log_term.x + d_log_scale.x;
        double dy_z = dk_z * (max_sinkage - overlap) + ray_kappa * (motion->max_sinkage.z - motion->overlap.z) +
                      motion->log_term.z + d_log_scale.z;
        d_law.x = motion->max_sinkage.x - (rate * dy_x - free_depth * dk_x / ray_kappa);
        d_law.z = motion->max_sinkage.z - (rate * dy_z - free_depth * dk_z / ray_kappa);
      }
    }
    sinkage = max_sinkage - depth;
  }
  on_rut = on_rut || rut > sinkage;
  if (on_rut) sinkage = rut;
  double compression = overlap - sinkage;
  int slack = b->unilateral && compression < 0.0;
  if (b->unilateral) compression = larger(compression, 0.0);
  Ray result;
  result.fz = vertical_rate * compression;
  result.along = result.fz / cos_angle;
  result.fx = -result.along * sin_angle;
  result.sinkage = sinkage;
  result.law_t = NAN;
  result.d_fz.x = result.d_fz.z = 0.0;
  if (motion && !slack) {
    Motion d_sinkage = on_rut ? motion->rut : d_law;
    result.d_fz.x = vertical_rate * (d_log_scale.x * compression + (motion->overlap.x - d_sinkage.x));
    result.d_fz.z = vertical_rate * (d_log_scale.z * compression + (motion->overlap.z - d_sinkage.z));
  }
  return result;
}

// snow.compaction_work_j_per_m2 at one position.
static double compaction_work(double sinkage, double max_sinkage, double strength) {
  if (!(max_sinkage > 0.0)) return 0.0;
  double u = smaller(larger(1.0 - sinkage / max_sinkage, 0.0), 1.0);
  double u_log_u = u == 0.0 || u == 1.0 ? 0.0 : u * log(u);  // 1 log 1 = 0: untouched snow, no logarithm
  return strength * max_sinkage * (1.0 - u + u_log_u);
}

// snow.law_depth_m: the snow depth h = z_w / (1 - rho_0 / rho_f) of the law's local constants.
static double law_depth(const SwBinding* b, double max_sinkage, double strength) {
  return max_sinkage / (1.0 - strength / b->final_strength);
}

// snow.bulldozing_resistance_n: a face `width` wide pushing the snow of strength P_w from `top` to `bottom` below
// its surface.
static double bulldozed_from_surface(const SwBinding* b, double strength, double depth) {
  depth = larger(depth, 0.0);
  return depth * (b->bulldozing_cohesive_pa + b->bulldozing_weight_per_m * strength * depth);
}

static double bulldozing(const SwBinding* b, double width, double strength, double bottom, double top) {
  double above = bulldozed_from_surface(b, strength, smaller(top, bottom));
  return width * (bulldozed_from_surface(b, strength, bottom) - above);
}

// A ray that pushes on nothing, its column at column_x: what ray() gives it, without evaluating the law.
static void slack_ray(double* scratch, int64_t rays, int64_t i, double sin_angle, double column_x, double* out_x,
                      double* out_sinkage) {
  scratch[i] = -0.0 * sin_angle;
  for (int k = 1; k < SW_SCRATCH_PER_RAY; k++) scratch[k * rays + i] = 0.0;
  out_x[i] = column_x;
  out_sinkage[i] = NAN;
}

// Where the track's wheels and its belly body are: each wheel's centre, the belly body's origin and rotation.
typedef struct {
  double centre[SW_MAX_WHEELS][3];
  double belly_pos[3], belly_mat[9];
} Poses;

// The poses at d's kinematics (a stage's: mj_forward's).
static void poses_of(const SwBinding* b, const mjData* d, Poses* poses) {
  for (int64_t wheel = 0; wheel < b->wheels; wheel++) {
    memcpy(poses->centre[wheel], d->xpos + 3 * b->wheel_body[wheel], 3 * sizeof(double));
  }
  if (b->torque_drive && b->belly_body >= 0) {
    memcpy(poses->belly_pos, d->xpos + 3 * b->belly_body, 3 * sizeof(double));
    memcpy(poses->belly_mat, d->xmat + 9 * b->belly_body, 9 * sizeof(double));
  } else {  // not read
    memset(poses->belly_pos, 0, sizeof(poses->belly_pos));
    memset(poses->belly_mat, 0, sizeof(poses->belly_mat));
  }
}

// A body's frame in the world: its origin, and its rotation matrix as xmat.
typedef struct {
  double pos[3], mat[9];
} Frame;

static void rotate(double result[3], const double mat[9], const double v[3]) {
  for (int i = 0; i < 3; i++) result[i] = mat[3 * i] * v[0] + mat[3 * i + 1] * v[1] + mat[3 * i + 2] * v[2];
}

static void turn(double mat[9], const double by[9]) {  // mat = mat by
  double product[9];
  for (int i = 0; i < 3; i++) {
    for (int k = 0; k < 3; k++) {
      product[3 * i + k] = mat[3 * i] * by[k] + mat[3 * i + 1] * by[3 + k] + mat[3 * i + 2] * by[6 + k];
    }
  }
  memcpy(mat, product, sizeof(product));
}

// Adds `body` and the bodies above it to the plan, each after its parent, with their orientation where `oriented`
// (a parent's always). Returns its index in the plan (-1: the world), or -2 where a body on the way is a mocap body
// or has a joint other than slide or hinge, or the chains pass more than SW_MAX_FRAMES bodies.
static int plan_body(const mjModel* m, SwPlan* plan, int body, int oriented) {
  if (body == 0) return -1;
  for (int i = 0; i < plan->count; i++) {
    if (plan->body[i] == body) {
      plan->oriented[i] = plan->oriented[i] || oriented;  // its parent is oriented already
      return i;
    }
  }
  if (plan->count == SW_MAX_FRAMES || m->body_mocapid[body] >= 0) return -2;
  for (int j = 0; j < m->body_jntnum[body]; j++) {
    int type = m->jnt_type[m->body_jntadr[body] + j];
    if (type != mjJNT_SLIDE && type != mjJNT_HINGE) return -2;
  }
  int parent = plan_body(m, plan, m->body_parentid[body], 1);
  if (parent == -2 || plan->count == SW_MAX_FRAMES) return -2;
  int i = plan->count++;
  plan->body[i] = body;
  plan->parent[i] = parent;
  plan->oriented[i] = oriented;
  return i;
}

// The plan that places b's wheels and (with torque drive) its belly body in m; `placed` 0 where plan_body finds none.
static void build_plan(const mjModel* m, const SwBinding* b, SwPlan* plan) {
  memset(plan, 0, sizeof(*plan));
  plan->model = m;
  plan->wheels = b->wheels;
  memcpy(plan->wheel_body, b->wheel_body, sizeof(plan->wheel_body));
  plan->belly_body = b->torque_drive ? b->belly_body : -1;
  int placed = 1;
  for (int64_t wheel = 0; wheel < b->wheels && placed; wheel++) {
    plan->wheel_frame[wheel] = plan_body(m, plan, (int)b->wheel_body[wheel], 0);
    placed = plan->wheel_frame[wheel] >= 0;  // a wheel is no world body
  }
  if (placed && plan->belly_body >= 0) {
    plan->belly_frame = plan_body(m, plan, (int)plan->belly_body, 1);
    placed = plan->belly_frame >= 0;
  }
  plan->placed = placed;
}

// Whether `plan` was built for b's bodies in m.
static int plan_fits(const mjModel* m, const SwBinding* b, const SwPlan* plan) {
  if (plan->model != m || plan->wheels != b->wheels || plan->belly_body != (b->torque_drive ? b->belly_body : -1)) {
    return 0;
  }
  for (int64_t wheel = 0; wheel < b->wheels; wheel++) {
    if (plan->wheel_body[wheel] != b->wheel_body[wheel]) return 0;
  }
  return 1;
}

// The frames of the plan's bodies at d's qpos, from the world down their joints as mj_kinematics composes them (the
// parent's frame, the body's offset, then each joint's motion about its anchor), with rotation matrices for its
// quaternions: their poses to rounding, without mj_kinematics' pass over every body, geom and site. A body that
// needs no orientation leaves out a last hinge about its origin (a wheel's spin), which moves no child.
static void run_plan(const mjModel* m, const mjData* d, const SwPlan* plan, Frame* frames) {
  static const Frame world = {{0.0, 0.0, 0.0}, {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}};
  for (int index = 0; index < plan->count; index++) {
    int body = plan->body[index];
    const Frame* parent = plan->parent[index] < 0 ? &world : &frames[plan->parent[index]];
    double* pos = frames[index].pos;
    double* mat = frames[index].mat;
    rotate(pos, parent->mat, m->body_pos + 3 * body);
    for (int i = 0; i < 3; i++) pos[i] += parent->pos[i];
    memcpy(mat, parent->mat, sizeof(frames[index].mat));
    const mjtNum* quat = m->body_quat + 4 * body;
    if (!(quat[0] == 1.0 && quat[1] == 0.0 && quat[2] == 0.0 && quat[3] == 0.0)) {
      double local[9];
      mju_quat2Mat(local, quat);
      turn(mat, local);
    }
    for (int j = 0; j < m->body_jntnum[body]; j++) {
      int joint = m->body_jntadr[body] + j, address = m->jnt_qposadr[joint];
      const mjtNum* axis = m->jnt_axis + 3 * joint;
      const mjtNum* anchor = m->jnt_pos + 3 * joint;  // in the body's frame
      double motion = d->qpos[address] - m->qpos0[address];
      if (m->jnt_type[joint] == mjJNT_SLIDE) {
        double along[3];
        rotate(along, mat, axis);
        for (int i = 0; i < 3; i++) pos[i] += along[i] * motion;
        continue;
      }
      int about_origin = anchor[0] == 0.0 && anchor[1] == 0.0 && anchor[2] == 0.0;
      if (!plan->oriented[index] && about_origin && j == m->body_jntnum[body] - 1) continue;
      double at[3];  // the anchor in the world, which the turn leaves in place
      rotate(at, mat, anchor);
      for (int i = 0; i < 3; i++) at[i] += pos[i];
      // Rodrigues' rotation about the joint's unit axis in the body's frame.
      double c = cos(motion), s = sin(motion), t = 1.0 - c, x = axis[0], y = axis[1], z = axis[2];
      double by[9] = {t * x * x + c,     t * x * y - s * z, t * x * z + s * y,  //
                      t * x * y + s * z, t * y * y + c,     t * y * z - s * x,  //
                      t * x * z - s * y, t * y * z + s * x, t * z * z + c};
      turn(mat, by);
      double moved[3];
      rotate(moved, mat, anchor);
      for (int i = 0; i < 3; i++) pos[i] = at[i] - moved[i];
    }
  }
}

// The poses at d's qpos without d's kinematics (advance's, after integration), by the instance's plan (built
// anew where the binding changed); 0 where the plan places none.
static int place(const mjModel* m, const mjData* d, SwInstance* self, Poses* poses) {
  const SwBinding* b = &self->binding;
  if (!plan_fits(m, b, &self->plan)) build_plan(m, b, &self->plan);
  if (!self->plan.placed) return 0;
  Frame frames[SW_MAX_FRAMES];
  run_plan(m, d, &self->plan, frames);
  for (int64_t wheel = 0; wheel < b->wheels; wheel++) {
    memcpy(poses->centre[wheel], frames[self->plan.wheel_frame[wheel]].pos, 3 * sizeof(double));
  }
  if (self->plan.belly_body >= 0) {
    memcpy(poses->belly_pos, frames[self->plan.belly_frame].pos, sizeof(poses->belly_pos));
    memcpy(poses->belly_mat, frames[self->plan.belly_frame].mat, sizeof(poses->belly_mat));
  } else {  // not read, as in poses_of
    memset(poses->belly_pos, 0, sizeof(poses->belly_pos));
    memset(poses->belly_mat, 0, sizeof(poses->belly_mat));
  }
  return 1;
}

// J^T F of a wheel's force (fx, fz) at its centre over its joint chain into qfrc: F . a for a slide joint,
// (a x (p - anchor)) . F for a hinge.
static void apply_force(const SwBinding* b, const mjData* d, int64_t wheel, double fx, double fz, mjtNum* qfrc) {
  const mjtNum* centre = d->xpos + 3 * b->wheel_body[wheel];
  for (int64_t k = 0; k < b->chain_length[wheel]; k++) {
    int64_t dof = b->chain_dof[wheel][k], joint = b->chain_joint[wheel][k];
    const mjtNum* a = d->xaxis + 3 * joint;
    if (b->chain_type[wheel][k] == mjJNT_SLIDE) {
      qfrc[dof] += fx * a[0] + fz * a[2];
    } else {
      double rx = centre[0] - d->xanchor[3 * joint];
      double ry = centre[1] - d->xanchor[3 * joint + 1];
      double rz = centre[2] - d->xanchor[3 * joint + 2];
      qfrc[dof] += fx * (a[1] * rz - a[2] * ry) + fz * (a[0] * ry - a[1] * rx);
    }
  }
}

// Whether the radial tyre's forces at d's kinematics are linearised about the base (WongContact.stage_forces):
// the stages of the step that began there, every wheel within SW_LINEAR_REACH_M of it.
static int near_base(const SwBinding* b, const mjData* d, const mjtNum* state) {
  if (!b->radial || !b->linear_stages || state[SW_STATE_HAS_BASE] == 0) return 0;
  if (state[SW_STATE_BASE_USES] >= SW_LINEAR_STAGES * state[SW_STATE_BASE_SPAN]) return 0;
  const mjtNum* base = state + SW_STATE_BASE;
  for (int64_t wheel = 0; wheel < b->wheels; wheel++) {
    const mjtNum* centre = d->xpos + 3 * b->wheel_body[wheel];
    if (!(fabs(centre[0] - base[SW_BASE_X * SW_MAX_WHEELS + wheel]) <= SW_LINEAR_REACH_M)) return 0;
    if (!(fabs(centre[2] - base[SW_BASE_Z * SW_MAX_WHEELS + wheel]) <= SW_LINEAR_REACH_M)) return 0;
  }
  return 1;
}

// How close a wheel at the last state's time must be to where advance placed it to be at that state, m per m of
// x (and at least 1e-12 m): mj_kinematics' and run_plan's placings agree to rounding (a few 1e-16 of x); any
// other state at that time, one whose qpos was set anew (a finite difference's too), is further.
#define SW_SAME_PLACE 1e-12

// How far a rut must stay below the law's sinkage for an evaluation to take the law's without deciding again,
// m: far beyond the rounding at which linear_stands_on_rut and the comparison after the law may disagree.
#define SW_RUT_CLEARANCE_M 1e-12

// Whether the forces advance kept for the point tyre's wheel at (x, z) are what an evaluation gets at d's state:
// d is at the last state (a step's first stage), and the rut under the wheel, which a commit of another track
// or a caller may have changed since, is the one advance saw there, or stays clear below the law's sinkage.
static int at_kept_forces(const SwBinding* b, const mjData* d, const mjtNum* state, int64_t wheel, double x,
                          double z) {
  double tolerance = SW_SAME_PLACE * larger(fabs(x), 1.0);
  if (state[SW_STATE_HAS_PREVIOUS] == 0 || d->time != state[SW_STATE_PREVIOUS_TIME] ||
      !(fabs(x - state[SW_STATE_PREVIOUS_X + wheel]) <= tolerance) ||
      !(fabs(z - state[SW_STATE_PREVIOUS_Z + wheel]) <= tolerance)) {
    return 0;
  }
  double seen = state[SW_STATE_KEPT_RUT + wheel], rut = rut_at(b, b->rut, x);
  double sinkage = state[SW_STATE_OUTPUT + SW_SINKAGE * SW_MAX_WHEELS + wheel];
  return rut == seen || (sinkage > seen && rut < sinkage - SW_RUT_CLEARANCE_M);  // NaN seen: neither
}

// The ground's forces on the track's wheels at `poses`, written to b->output (with `linear` the columns
// are left as they were) and added to `qfrc` unless it is NULL; `state` holds each wheel's traction command.
// With `linear` the radial tyre's rays' resultant is the base's, moved by its Jacobian (WongContact.stage_forces);
// with `rebase` a full evaluation becomes the base, used `uses` times already. With `forces_only` (no torque drive)
// the resistance, an output no stage's force depends on, is left out (written as 0), and the point tyre's wheels
// at the state advance kept take its fx and fz and write nothing else.
static void law(SwBinding* b, const mjData* d, const Poses* poses, mjtNum* state, int linear, int rebase,
                int uses, int forces_only, mjtNum* qfrc) {
  const mjtNum* command = state + SW_STATE_COMMAND;
  mjtNum* base = state + SW_STATE_BASE;
  rebase = rebase && b->radial && b->linear_stages && !linear;
  int64_t n = b->samples, rays = b->rays, wheels = b->wheels;
  const double* sx = b->surface_x;
  double per_sample = 1.0 / (sx[1] - sx[0]);
  double* scratch = b->scratch;
  double* out = b->output;
  int64_t columns = SW_OUTPUTS * wheels;
  double belly_share = 0.0, belly_load = 0.0;
  if (b->torque_drive && b->belly_body >= 0) {
    // WongContact.belly_forces_n at the belly point, shared by the wheels: its drag, then its support.
    const double* m9 = poses->belly_mat;
    double ox = b->belly_offset[0], oy = b->belly_offset[1], oz = b->belly_offset[2];
    double belly_x = poses->belly_pos[0] + ((m9[0] * ox + m9[1] * oy) + m9[2] * oz);
    double belly_z = poses->belly_pos[2] + ((m9[6] * ox + m9[7] * oy) + m9[8] * oz);
    int64_t j = bracket(sx, n, per_sample, belly_x);
    double penetration = larger(interpolate(sx, b->snow_top, n, belly_x, j) - belly_z, 0.0);
    double belly_sinkage = interpolate(sx, b->max_sinkage, n, belly_x, j);
    double strength = interpolate(sx, b->strength, n, belly_x, j);
    double work = compaction_work(smaller(penetration, belly_sinkage), belly_sinkage, strength);
    double beyond = belly_sinkage > 0.0 ? penetration - belly_sinkage : 0.0;  // what its compaction cannot absorb
    double pushed = bulldozing(b, b->belly_width, strength, beyond, 0.0);
    belly_share = (b->belly_width * work + pushed) / (double)wheels;
    // Its support: the Wong pressure of the penetration over the belly's area, held.
    double held = b->belly_max_pressure_per_strength * strength;
    double compacted = belly_sinkage > 0.0 ? penetration / belly_sinkage : 0.0;
    double pressure = compacted < 1.0 ? -strength * log1p(-smaller(compacted, 1.0)) : held;
    belly_load = b->belly_area * smaller(pressure, held) / (double)wheels;
  }
  if (rebase) {
    state[SW_STATE_HAS_BASE] = 1;
    state[SW_STATE_BASE_USES] = uses;
    state[SW_STATE_BASE_SPAN] = 1;
  }
  if (linear && qfrc) state[SW_STATE_BASE_USES] += 1;  // a stage's (advance's linear outputs use none)
  for (int64_t wheel = 0; wheel < wheels; wheel++) {
    double x = poses->centre[wheel][0], z = poses->centre[wheel][2];
    if (forces_only && !b->radial && at_kept_forces(b, d, state, wheel, x, z)) {
      double kept_fx = state[SW_STATE_OUTPUT + SW_FX * SW_MAX_WHEELS + wheel];
      double kept_fz = state[SW_STATE_OUTPUT + SW_FZ * SW_MAX_WHEELS + wheel];
      out[SW_FX * wheels + wheel] = kept_fx;
      out[SW_FZ * wheels + wheel] = kept_fz;
      if (qfrc) apply_force(b, d, wheel, kept_fx, kept_fz, qfrc);
      continue;
    }
    int64_t j = bracket(sx, n, per_sample, x);
    double max_sinkage = interpolate(sx, b->max_sinkage, n, x, j);
    double ray_fx, fz, sinkage, normal, area;
    double read_x = x;  // where a snow field's strips are read for the compaction resistance
#define BASE(k) base[(k) * SW_MAX_WHEELS + wheel]
    if (linear) {
      double dx = x - BASE(SW_BASE_X), dz = z - BASE(SW_BASE_Z);
      ray_fx = BASE(SW_BASE_FX) + (BASE(SW_BASE_FX_X) * dx + BASE(SW_BASE_FX_Z) * dz);
      fz = BASE(SW_BASE_FZ) + (BASE(SW_BASE_FZ_X) * dx + BASE(SW_BASE_FZ_Z) * dz);
      if (b->unilateral && fz < 0.0) {  // the rays push: a resultant that would pull is the tyre leaving
        ray_fx = 0.0;
        fz = 0.0;
      }
      normal = hypot(ray_fx, fz);
      sinkage = BASE(SW_BASE_SINKAGE);
      area = BASE(SW_BASE_AREA);
      read_x = BASE(SW_BASE_READ_X) + dx;  // the base's leading column, moved with the wheel
    } else if (b->radial) {
      double deepest = -INFINITY, leading = -INFINITY;  // the deepest loaded column, the one furthest ahead
      // The roots of the last rays solved one after the other (NAN: none), the latest first, and its ray: the next
      // ray's first guess extrapolates them, the roots varying smoothly from ray to ray (2.3 evaluations a solved
      // ray on bumps 1-3 under 14.5 cm of snow with square_root_law's 1e-7 stop, 2.1 with its 1e-5 one, from 2.9
      // with the neighbour's root alone, 4.2 with none; a fourth root gains nothing).
      double solved[3] = {NAN, NAN, NAN};
      int64_t latest = -2;
      double* out_x = out + columns + wheel * rays;
      double* out_sinkage = out + columns + (wheels + wheel) * rays;
      // The highest surface within the tyre's reach: a ray tip above it is clear without looking closer.
      int64_t first_block = bracket(sx, n, per_sample, x - b->radius) / SW_SURFACE_BLOCK;
      int64_t last_block = (bracket(sx, n, per_sample, x + b->radius) + 1) / SW_SURFACE_BLOCK;
      double reach_top = -INFINITY;
      for (int64_t k = first_block; k <= last_block; k++) reach_top = larger(reach_top, b->block_top[k]);
      // The rays at either end of the fan clear of it are left out (their columns as they were, their forces
      // zeros in the sums) but where every output is written.
      int64_t first_ray = 0, end_ray = rays;
      while (!b->full_outputs && first_ray < rays &&
             z - b->radius * b->ray_cos[first_ray] > reach_top + SW_RAY_CLEARANCE_M) {
        first_ray++;
      }
      while (!b->full_outputs && end_ray > first_ray &&
             z - b->radius * b->ray_cos[end_ray - 1] > reach_top + SW_RAY_CLEARANCE_M) {
        end_ray--;
      }
      b->rays_first[wheel] = first_ray;
      b->rays_end[wheel] = end_ray;
      for (int64_t i = first_ray; i < end_ray; i++) {
        double sin_angle = b->ray_sin[i], cos_angle = b->ray_cos[i];
        double tip_x = x + b->radius * sin_angle;
        double tip_z = z - b->radius * cos_angle;
        int64_t jt = 0;
        int clear = tip_z > reach_top + SW_RAY_CLEARANCE_M;
        if (!clear) {
          jt = bracket(sx, n, per_sample, tip_x);
          double top = larger(b->block_top[jt / SW_SURFACE_BLOCK], b->block_top[(jt + 1) / SW_SURFACE_BLOCK]);
          clear = tip_z > top + SW_RAY_CLEARANCE_M;
        }
        if (clear) {  // clear of the surface: what ray() gives for a negative overlap, without evaluating it
          slack_ray(scratch, rays, i, sin_angle, tip_x, out_x, out_sinkage);
          continue;
        }
        // The ray's inputs and, along the wheel's motion in x and z, their derivatives (WongContact._radial).
        RayMotion motion;
        double surface_gradient, slope_gradient;
        double overlap = interpolate_gradient(sx, b->surface_z, n, tip_x, jt, &surface_gradient) - tip_z;
        double slope = interpolate_gradient(sx, b->surface_slope, n, tip_x, jt, &slope_gradient);
        motion.overlap.x = surface_gradient;
        motion.overlap.z = -1.0;
        double incidence = larger(cos_angle + slope * sin_angle, b->min_incidence);
        motion.incidence.x = cos_angle + slope * sin_angle > b->min_incidence ? slope_gradient * sin_angle : 0.0;
        motion.incidence.z = 0.0;
        // The ray presses the snow under its end: its tip moved back along it by the least shortening the snow
        // allows (WongContact._radial).
        double tip_max_sinkage_gradient;
        double tip_max_sinkage = interpolate_gradient(sx, b->max_sinkage, n, tip_x, jt, &tip_max_sinkage_gradient);
        int through = overlap > tip_max_sinkage;
        double pressed = larger(overlap - tip_max_sinkage, 0.0);
        // A ray that presses nothing through has its column under its tip: what the expressions below give for a
        // zero `pressed`, to the bit, without their divisions.
        double column_x = tip_x;
        Motion d_column = {1.0, copysign(0.0, -sin_angle)};
        if (pressed != 0.0) {
          column_x = tip_x - pressed / incidence * sin_angle;
          d_column.x = 1.0 - sin_angle * ((through ? motion.overlap.x - tip_max_sinkage_gradient : 0.0) -
                                          pressed * motion.incidence.x / incidence) / incidence;
          d_column.z = -sin_angle * (through ? -1.0 : 0.0) / incidence;
        }
        double gr;
        double column_rut = rut_gradient_at(b, b->rut, column_x, &gr);
        // On a snow field the square-root rays' columns press each strip under the footprint from its own level.
        Strips strips;
        strips.count = b->square_root_rays ? b->field_strips : 0;
        double column_top = column_rut;  // the shallowest level the column meets
        if (strips.count > 0) {
          // A strip pressed below the column's z_w holds it at z_w (strips_law's levels).
          double cap = interpolate(sx, b->max_sinkage, n, column_x, bracket(sx, n, per_sample, column_x));
          column_top = INFINITY;
          for (int64_t row = 0; row < strips.count; row++) {
            double g;
            strips.level[row] = rut_gradient_at(b, b->field_rows + row * b->rut_nodes, column_x, &g);
            strips.motion[row] = (Motion){g * d_column.x, g * d_column.z};
            column_top = smaller(column_top, smaller(strips.level[row], cap));
          }
        }
        if (b->unilateral && overlap <= column_top) {
          // Its column is pressed at least as deep as it reaches (or it is clear of the snow): the ray is slack
          // whatever the law gives, as ray() would find, so the law is not evaluated.
          slack_ray(scratch, rays, i, sin_angle, column_x, out_x, out_sinkage);
          continue;
        }
        // A column under its tip (the ray not through the snow) reads the samples the tip read.
        int64_t jc = column_x == tip_x ? jt : bracket(sx, n, per_sample, column_x);
        double gm = tip_max_sinkage_gradient, gk, gl = 0.0, column_log = 0.0;
        double column_max_sinkage = column_x == tip_x ? tip_max_sinkage
                                                      : interpolate_gradient(sx, b->max_sinkage, n, column_x, jc, &gm);
        double column_kappa = interpolate_gradient(sx, b->kappa, n, column_x, jc, &gk);
        if (!b->square_root_rays) {  // ln(kappa z_w) is the linear law's alone
          column_log = interpolate_gradient(sx, b->log_kappa_max_sinkage, n, column_x, jc, &gl);
        }
        motion.max_sinkage = (Motion){gm * d_column.x, gm * d_column.z};
        motion.kappa = (Motion){gk * d_column.x, gk * d_column.z};
        motion.log_term = (Motion){gl * d_column.x, gl * d_column.z};
        motion.rut = (Motion){gr * d_column.x, gr * d_column.z};
        int next_to_latest = latest == i - 1;  // else the roots before are not its neighbours'
        double guess = solved[0];
        if (next_to_latest && solved[2] == solved[2]) {
          guess = 3.0 * (solved[0] - solved[1]) + solved[2];
        } else if (next_to_latest && solved[1] == solved[1]) {
          guess = 2.0 * solved[0] - solved[1];
        }
        Ray r = ray(b, overlap, cos_angle, sin_angle, slope, b->ray_stiffness[i], b->ray_area[i], column_max_sinkage,
                    column_kappa, column_log, column_rut, &motion, guess, strips.count > 0 ? &strips : NULL);
        if (r.law_t == r.law_t) {
          solved[2] = next_to_latest ? solved[1] : NAN;
          solved[1] = next_to_latest ? solved[0] : NAN;
          solved[0] = r.law_t;
          latest = i;
        }
        // The Jacobian's terms, summed as WongContact._radial sums them (d fx = -d fz / cos * sin, np.sum): its
        // terms of either sign largely cancel, and a sum in another order would differ in its last digits.
        scratch[3 * rays + i] = r.d_fz.x;
        scratch[4 * rays + i] = r.d_fz.z;
        scratch[5 * rays + i] = -r.d_fz.x / cos_angle * sin_angle;
        scratch[6 * rays + i] = -r.d_fz.z / cos_angle * sin_angle;
        scratch[i] = r.fx;
        scratch[rays + i] = r.fz;
        scratch[2 * rays + i] = r.fz > 0.0 ? b->ray_area[i] : 0.0;
        if (r.fz > 0.0) {
          deepest = larger(deepest, r.sinkage);
          leading = larger(leading, column_x);
        }
        out_x[i] = column_x;
        out_sinkage[i] = r.fz > 0.0 ? r.sinkage : NAN;
      }
      double totals[SW_SCRATCH_PER_RAY];
      sums_within(scratch, rays, SW_SCRATCH_PER_RAY, rays, first_ray, end_ray, totals);
      ray_fx = totals[0];
      fz = totals[1];
      normal = hypot(ray_fx, fz);
      area = totals[2];
      Motion d_fz = {totals[3], totals[4]};
      Motion d_fx = {totals[5], totals[6]};
      // The deepest loaded column; a wheel in the air stands over the rut under its centre.
      sinkage = isfinite(deepest) ? deepest : rut_at(b, b->rut, x);
      if (isfinite(leading)) read_x = leading;
      if (rebase) {
        BASE(SW_BASE_X) = x;
        BASE(SW_BASE_Z) = z;
        BASE(SW_BASE_FX) = ray_fx;
        BASE(SW_BASE_FZ) = fz;
        BASE(SW_BASE_FX_X) = d_fx.x;
        BASE(SW_BASE_FX_Z) = d_fx.z;
        BASE(SW_BASE_FZ_X) = d_fz.x;
        BASE(SW_BASE_FZ_Z) = d_fz.z;
        BASE(SW_BASE_SINKAGE) = sinkage;
        BASE(SW_BASE_AREA) = area;
        BASE(SW_BASE_READ_X) = read_x;
      }
    } else {
      double overlap = interpolate(sx, b->surface_z, n, x, j) - (z - b->radius);
      double cos_angle = 1.0, sin_angle = 0.0, slope = 0.0;
      if (b->normal_force) {
        double angle = atan(interpolate(sx, b->surface_slope, n, x, j));
        cos_angle = cos(angle);
        sin_angle = sin(angle);
        slope = tan(angle);
      }
      Ray r = ray(b, overlap, cos_angle, sin_angle, slope, b->ray_stiffness[0], b->ray_area[0], max_sinkage,
                  interpolate(sx, b->kappa, n, x, j), interpolate(sx, b->log_kappa_max_sinkage, n, x, j),
                  rut_at(b, b->rut, x), NULL, NAN, NULL);
      ray_fx = r.fx;
      fz = r.fz;
      sinkage = r.sinkage;
      normal = r.along;
      area = fz > 0.0 ? b->contact_area : 0.0;
    }
    double fx = ray_fx, resistance = 0.0, traction = 0.0;
    if (!forces_only) {
      double loaded = larger(normal, 0.0);
      double rolling = b->rolling_coefficient * loaded;
      double not_by_rays = rolling;  // what the radial tyre's rays do not push back: rolling and the rut's
      resistance = rolling;
      if (b->rut_nodes > 0) {
        double met = rut_at(b, b->met_rut[wheel], x);
        double strength = interpolate(sx, b->strength, n, x, j);
        if (met > 0.0) {  // in the rut of the wheels ahead (snow.trailing_resistance_n)
          double depth = law_depth(b, max_sinkage, strength);
          not_by_rays = not_by_rays + b->trailing_coefficient[wheel] * larger(depth / b->trailing_depth_scale, 1.0) *
                                          larger(fz, 0.0);
        }
        // A tyre buried past its centre bulldozes the snow a radius ahead between its centre and its top, over the
        // rut it meets and above the ground (WongContact._wheel_forces).
        double ahead_x = x + b->radius;
        int64_t ja = bracket(sx, n, per_sample, ahead_x);
        double met_ahead = rut_at(b, b->met_rut[wheel], ahead_x);
        double centre_depth = interpolate(sx, b->snow_top, n, ahead_x, ja) - met_ahead - z;
        if (centre_depth > 0.0) {  // else it meets nothing to push
          double ahead_strength = interpolate(sx, b->strength, n, ahead_x, ja);
          double snow_depth = law_depth(b, interpolate(sx, b->max_sinkage, n, ahead_x, ja), ahead_strength);
          double bottom = smaller(centre_depth, snow_depth - met_ahead);
          not_by_rays = not_by_rays + bulldozing(b, b->tire_width, ahead_strength, bottom, centre_depth - b->radius);
        }
        // Bekker's compaction resistance of the snow this wheel presses anew: on a snow field under the point tyre
        // and the square-root rays each strip from its own level to at most its own z_w, read ahead of where the
        // tyre presses (WongContact._wheel_forces, TrackRuts.strips_compaction_work_j_per_m2).
        int64_t node =  // the node the strips, and the square-root rays' rut, are read at (TrackRuts)
            (int64_t)floor((read_x - b->rut_start) / b->rut_spacing) + SW_STRIP_LOOKAHEAD_NODES - b->rut_first;
        node = node < 0 ? 0 : (node > b->rut_nodes - 1 ? b->rut_nodes - 1 : node);
        if (b->field_strips > 0 && (!b->radial || b->square_root_rays)) {
          double total = 0.0;
          for (int64_t row = 0; row < b->field_strips; row++) {
            double cap = b->field_caps[row * b->rut_nodes + node];
            double pressed = compaction_work(smaller(sinkage, cap), cap, strength);
            double already = compaction_work(b->field_rows[row * b->rut_nodes + node], cap, strength);
            total = total + larger(pressed - already, 0.0);
          }
          resistance = not_by_rays + b->tire_width * (total / (double)b->field_strips);
        } else {
          // The square-root rays' leading column (linearised: the base's, moved) from the track's rut there, as
          // the strips are read (WongContact._wheel_forces, TrackRuts.rut_ahead_m).
          double from = b->radial && b->square_root_rays ? b->rut[node] : met;
          double pressed = compaction_work(sinkage, max_sinkage, strength);
          double already = compaction_work(from, max_sinkage, strength);
          resistance = not_by_rays + b->tire_width * larger(pressed - already, 0.0);
        }
      }
      if (b->torque_drive) {
        double shear = area * b->cohesion_pa + loaded * b->tan_friction;
        if (!(loaded > 0.0)) shear = 0.0;  // a wheel in the air has no traction
        double limit = max_sinkage > 0.0 ? shear : b->bare_friction * loaded;
        traction = smaller(larger(command[wheel], -limit), limit);
        double applied = b->radial ? not_by_rays : resistance;
        if (b->belly_body >= 0) {
          resistance = resistance + belly_share;
          applied = applied + belly_share;
        }
        fx = ray_fx + traction - applied;
      }
    }
    out[SW_FX * wheels + wheel] = fx;
    out[SW_FZ * wheels + wheel] = fz;
    out[SW_NORMAL * wheels + wheel] = normal;
    out[SW_SINKAGE * wheels + wheel] = sinkage;
    out[SW_RESISTANCE * wheels + wheel] = resistance;
    out[SW_TRACTION * wheels + wheel] = traction;
    out[SW_BELLY_LOAD * wheels + wheel] = belly_load;
    out[SW_BELLY_DRAG * wheels + wheel] = belly_share;
#undef BASE
    if (qfrc) apply_force(b, d, wheel, fx, fz + belly_load, qfrc);  // the belly rests on the snow through the wheels
  }
}

// ---------------------------------------------------------------------------------------------------------
// The ruts (snow.RutMemory.commit and .press, TrackRuts.press)

// The nodes a commit or press deepens (np.maximum into each target: the deeper, NaN if either), buffered: each
// chunk of values goes into every target in one branch-free loop, which the compiler vectorises.
#define SW_PRESS_CHUNK 256
typedef struct {
  double* const* targets;
  int64_t count;
  int64_t start;  // the node index of values[0]
  int64_t filled;
  double values[SW_PRESS_CHUNK];
} Deepening;

static void deepen_flush(Deepening* p) {
  const double* restrict values = p->values;
  for (int64_t row = 0; row < p->count; row++) {
    double* restrict node = p->targets[row] + p->start;
    for (int64_t k = 0; k < p->filled; k++) {
      double old = node[k], value = values[k];
      node[k] = (!(old >= value) & (old == old)) ? value : old;
    }
  }
  p->start += p->filled;
  p->filled = 0;
}

static inline void deepen_next(Deepening* p, double value) {
  p->values[p->filled++] = value;
  if (p->filled == SW_PRESS_CHUNK) deepen_flush(p);
}

// A Deepening of `count` node arrays from node index `start` on (its values are written before they are read).
static void deepen_from(Deepening* p, double* const* targets, int64_t count, int64_t start) {
  p->targets = targets;
  p->count = count;
  p->start = start;
  p->filled = 0;
}

// RutMemory.commit: the nodes passed between two step ends. Returns 0 if none, else the span in first/last.
static int commit_nodes(const SwBinding* b, double* const* targets, int64_t target_count, double x0, double x1,
                        double s0, double s1, int64_t* first_out, int64_t* last_out) {
  if (x1 < x0) {
    double t = x0;
    x0 = x1;
    x1 = t;
    t = s0;
    s0 = s1;
    s1 = t;
  }
  int64_t first = (int64_t)floor((x0 - b->rut_start) / b->rut_spacing) + 1;
  int64_t last = (int64_t)floor((x1 - b->rut_start) / b->rut_spacing);
  if (first < b->rut_first) first = b->rut_first;
  if (last > b->rut_first + b->rut_nodes - 1) last = b->rut_first + b->rut_nodes - 1;
  double span = x1 - x0;
  Deepening deepening;
  deepen_from(&deepening, targets, target_count, first - b->rut_first);
  for (int64_t k = first; k <= last; k++) {
    double node_x = b->rut_start + b->rut_spacing * (double)k;
    double weight = span > 0 ? (node_x - x0) / span : 1.0;
    deepen_next(&deepening, s0 + weight * (s1 - s0));
  }
  deepen_flush(&deepening);
  *first_out = first;
  *last_out = last;
  return last >= first;
}

// RutMemory.press: the loaded (finite-sinkage) columns in order of x (a stable sort), linear between them.
static int press_nodes(const SwBinding* b, double* const* targets, int64_t target_count, const double* column_x,
                       const double* column_sinkage, int64_t rays_first, int64_t rays_end, double* xp, double* fp,
                       int64_t* first_out, int64_t* last_out) {
  int64_t count = 0;
  for (int64_t i = rays_first; i < rays_end; i++) {
    if (isfinite(column_sinkage[i])) {
      xp[count] = column_x[i];
      fp[count] = column_sinkage[i];
      count++;
    }
  }
  if (count == 0) return 0;
  for (int64_t i = 1; i < count; i++) {  // insertion sort: stable, and the columns come nearly in order
    double x = xp[i], f = fp[i];
    int64_t k = i;
    while (k > 0 && xp[k - 1] > x) {
      xp[k] = xp[k - 1];
      fp[k] = fp[k - 1];
      k--;
    }
    xp[k] = x;
    fp[k] = f;
  }
  int64_t first = (int64_t)ceil((xp[0] - b->rut_start) / b->rut_spacing);
  int64_t last = (int64_t)floor((xp[count - 1] - b->rut_start) / b->rut_spacing);
  if (first < b->rut_first) first = b->rut_first;
  if (last > b->rut_first + b->rut_nodes - 1) last = b->rut_first + b->rut_nodes - 1;
  // np.interp of the columns at the nodes: those before the first column and from the last on take their ends'
  // sinkage; those between, from the last column at or before them, the slope to the next (duplicate columns
  // leave no nodes between them), as np.interp's precomputed slopes.
  Deepening deepening;
  deepen_from(&deepening, targets, target_count, first - b->rut_first);
  int64_t k = first;
  double node_x = b->rut_start + b->rut_spacing * (double)k;
  for (; k <= last && node_x < xp[0]; node_x = b->rut_start + b->rut_spacing * (double)++k) {
    deepen_next(&deepening, fp[0]);
  }
  for (int64_t j = 0; j + 1 < count && k <= last; j++) {
    if (!(node_x < xp[j + 1])) continue;
    double slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]);
    for (; k <= last && node_x < xp[j + 1]; node_x = b->rut_start + b->rut_spacing * (double)++k) {
      double value = fp[j];
      if (xp[j] != node_x) {
        value = slope * (node_x - xp[j]) + fp[j];
        if (value != value) {
          value = slope * (node_x - xp[j + 1]) + fp[j + 1];
          if (value != value && fp[j] == fp[j + 1]) value = fp[j];
        }
      }
      deepen_next(&deepening, value);
    }
  }
  for (; k <= last; k++) deepen_next(&deepening, fp[count - 1]);
  deepen_flush(&deepening);
  *first_out = first;
  *last_out = last;
  return last >= first;
}

// One wheel's press over the step just completed into `count` node arrays.
static int press(const SwBinding* b, int64_t wheel, const mjtNum* state, double x, double* const* targets,
                 int64_t count, int64_t* first, int64_t* last) {
  const double* out = b->output;
  int64_t wheels = b->wheels, rays = b->rays;
  if (b->radial) {
    const double* column_x = out + SW_OUTPUTS * wheels + wheel * rays;
    const double* column_sinkage = out + SW_OUTPUTS * wheels + (wheels + wheel) * rays;
    // The sort's room: the scratch array, whose ray forces are summed already.
    return press_nodes(b, targets, count, column_x, column_sinkage, b->rays_first[wheel], b->rays_end[wheel],
                       b->scratch, b->scratch + rays, first, last);
  }
  return commit_nodes(b, targets, count, state[SW_STATE_PREVIOUS_X + wheel], x,
                      state[SW_STATE_PREVIOUS_SINKAGE + wheel], out[SW_SINKAGE * wheels + wheel], first, last);
}

// TrackRuts.commit of the step just completed: each wheel presses the rut and the ruts the wheels behind it
// meet, or on a snow field the strips under it (each at most to its z_w), whose mean those ruts then take.
static void commit(const SwBinding* b, const Poses* poses, const mjtNum* state) {
  int64_t wheels = b->wheels, nodes = b->rut_nodes, first, last;
  for (int64_t wheel = 0; wheel < wheels; wheel++) {
    double x = poses->centre[wheel][0];
    if (b->field_strips == 0) {  // one pass over the columns for the rut and the met ruts behind
      double* targets[SW_MAX_WHEELS];
      targets[0] = b->rut;
      for (int64_t behind = wheel + 1; behind < wheels; behind++) targets[behind - wheel] = b->met_rut[behind];
      press(b, wheel, state, x, targets, wheels - wheel, &first, &last);
      continue;
    }
    int64_t strips = b->field_strips;
    double* rows[strips];
    for (int64_t row = 0; row < strips; row++) rows[row] = b->field_rows + row * nodes;
    if (!press(b, wheel, state, x, rows, strips, &first, &last)) continue;
    int64_t lo = first - b->rut_first, hi = last - b->rut_first + 1;
    for (int64_t row = 0; row < strips; row++) {  // np.minimum: no strip deeper than its own z_w
      double* grid = b->field_rows + row * nodes;
      const double* caps = b->field_caps + row * nodes;
      for (int64_t i = lo; i < hi; i++) {
        if (!(grid[i] <= caps[i]) && grid[i] == grid[i]) grid[i] = caps[i];
      }
    }
    // snow.footprint_mean_m, in its order.
    for (int64_t behind = wheel; behind < wheels; behind++) {
      double* target = behind == wheel ? b->rut : b->met_rut[behind];
      for (int64_t i = lo; i < hi; i++) {
        double total = 0.0;
        for (int64_t row = 1; row < strips; row++) total += b->field_rows[row * nodes + i] - b->field_rows[i];
        target[i] = b->field_rows[i] + total / (double)strips;
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------------------
// The plugin

static int g_slot = -1;

static SwBinding* binding(const mjData* d, int instance) { return (SwBinding*)d->plugin_data[instance]; }

static mjtNum* state_of(const mjModel* m, mjData* d, int instance) {
  return d->plugin_state + m->plugin_stateadr[instance];
}

static int nstate(const mjModel* m, int instance) {
  char error[600];
  int size = sw_state_size(m, instance, error, sizeof(error));
  if (size < 0) mju_error("%s", error);
  return size;
}

static int init(const mjModel* m, mjData* d, int instance) {
  SwInstance* self = (SwInstance*)calloc(1, sizeof(SwInstance));
  if (!self) return -1;
  self->binding.belly_body = -1;
  d->plugin_data[instance] = (uintptr_t)self;
  char error[600];
  if (sw_configure(m, state_of(m, d, instance), instance, self, error, sizeof(error))) {
    free(self->owned);
    free(self->terrain);
    free(self);
    d->plugin_data[instance] = 0;
    mju_error("%s", error);
    return -1;
  }
  return 0;
}

static void destroy(mjData* d, int instance) {
  SwInstance* self = (SwInstance*)d->plugin_data[instance];
  if (self) {
    free(self->owned);
    free(self->terrain);
  }
  free(self);
  d->plugin_data[instance] = 0;
}

// A configured instance used with another model than it was configured from (mujoco.rollout steps one mjData with
// each of its models; mj_resetData may be given another) configures itself again from that one: its keys, wheels
// and ground are that model's. One that failed to (mju_error) tries again at each use, so that it never runs on.
static int stale(const SwInstance* self, const mjModel* m) {
  return self && (self->reconfigure || (self->model && self->model != m));
}

static void rebind(const mjModel* m, mjtNum* state, SwInstance* self, int instance) {
  int size = self->state_size;
  if (m->plugin_statenum[instance] != size) {
    mju_error("snowcontact.wong instance '%s': used with a model whose plugin state has %d numbers, not the %d "
              "of the model its mjData was made for (a track or rut of another length)",
              sw_instance_name(m, instance), m->plugin_statenum[instance], size);
  }
  free(self->owned);
  free(self->terrain);
  memset(self, 0, sizeof(*self));
  self->binding.belly_body = -1;
  self->state_size = size;
  self->reconfigure = 1;
  char error[600];
  if (sw_configure(m, state, instance, self, error, sizeof(error))) mju_error("%s", error);
  self->model = m;  // also where that model's instance names no wheels: it then adds no force
  self->reconfigure = 0;
}

static void reset(const mjModel* m, mjtNum* plugin_state, void* plugin_data, int instance) {
  SwInstance* self = (SwInstance*)plugin_data;
  if (stale(self, m)) rebind(m, plugin_state, self, instance);  // first: its state's size, then that model's start
  memset(plugin_state, 0, sizeof(mjtNum) * m->plugin_statenum[instance]);
  int lead = 1;  // the speed controller's integral lives in the first instance
  for (int i = 0; i < instance; i++) lead = lead && m->plugin[i] != g_slot;
  if (!self) return;
  sw_start(self, plugin_state, lead);
  self->sampled = 0;  // a configured instance samples the ground again: the model's geoms may have moved since
}

// A configured instance takes its track's samples at its first evaluation, when the geoms' poses are known, and
// again at the first after a reset.
static int ready(const mjModel* m, mjData* d, int instance) {
  SwInstance* self = (SwInstance*)d->plugin_data[instance];
  if (stale(self, m)) rebind(m, state_of(m, d, instance), self, instance);  // only a configured one knows its model
  if (!self || (!self->binding.bound && !self->configured)) return 0;
  if (self->configured && !self->sampled) {
    char error[600];
    if (sw_sample_track(m, d, self, error, sizeof(error))) mju_error("%s", error);
    self->binding.bound = 1;
  }
  return self->binding.bound;
}

// The outputs of the state just evaluated, at `poses` and d's time, as the last state's: the next commit presses
// from there.
static void keep_outputs(const mjData* d, const SwBinding* b, const Poses* poses, mjtNum* state) {
  state[SW_STATE_PREVIOUS_TIME] = d->time;
  for (int64_t wheel = 0; wheel < b->wheels; wheel++) {
    state[SW_STATE_KEPT_RUT + wheel] = NAN;  // advance sets it where its forces may be taken again
    state[SW_STATE_PREVIOUS_X + wheel] = poses->centre[wheel][0];
    state[SW_STATE_PREVIOUS_Z + wheel] = poses->centre[wheel][2];
    state[SW_STATE_PREVIOUS_SINKAGE + wheel] = b->output[SW_SINKAGE * b->wheels + wheel];
    for (int k = 0; k < SW_OUTPUTS; k++) {
      state[SW_STATE_OUTPUT + k * SW_MAX_WHEELS + wheel] = b->output[k * b->wheels + wheel];
    }
  }
  state[SW_STATE_HAS_PREVIOUS] = 1;
}

// A tyre deflected past its rim at the start (its normal force over its stiffness, more than the section height of
// the HMMWV's 37x12.5R16.5, (37 - 16.5) / 2 inches = 0.55 of its radius): the scene starts its wheels buried in
// the snow (a keyframe made for less snow, say), and the crushed tyre throws the vehicle up. One warning line; the
// run goes on.
#define SW_RIM_DEFLECTION_PER_RADIUS 0.55

static void warn_if_crushed(const mjModel* m, int instance, const SwBinding* b) {
  for (int64_t wheel = 0; wheel < b->wheels; wheel++) {
    double deflection = b->output[SW_NORMAL * b->wheels + wheel] / b->tire_stiffness;
    if (!(deflection > SW_RIM_DEFLECTION_PER_RADIUS * b->radius)) continue;
    mju_warning("snowcontact.wong instance '%s': wheel '%s' starts with its tyre deflected %.3g m (its load over "
                "its stiffness), past its rim (%.3g m): it starts buried in the snow; start the scene from a pose "
                "at rest on this snow",
                sw_instance_name(m, instance), m->names + m->name_bodyadr[b->wheel_body[wheel]], deflection,
                SW_RIM_DEFLECTION_PER_RADIUS * b->radius);
    return;
  }
}

static void compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  if (!(capability_bit & mjPLUGIN_PASSIVE) || !ready(m, d, instance)) return;
  mjtNum* state = state_of(m, d, instance);
  SwBinding* b = binding(d, instance);
  // A configured instance's first evaluation after a reset is at the state the run starts from: its outputs
  // are the first row's, as BoundContact.start makes them for a bound one. Until a state is kept every output
  // is written: they are the first row's.
  int starts = ((SwInstance*)d->plugin_data[instance])->configured && state[SW_STATE_HAS_PREVIOUS] == 0;
  int forces_only = !b->torque_drive && !b->full_outputs && state[SW_STATE_HAS_PREVIOUS] != 0;
  Poses poses;
  poses_of(b, d, &poses);
  // Without a base (after a reset) this evaluation, the first stage of a step, becomes it.
  law(b, d, &poses, state, near_base(b, d, state), state[SW_STATE_HAS_BASE] == 0, 1, forces_only, d->qfrc_passive);
  if (starts) {  // a run begins (after a reset, or from a start state mujoco.rollout or mj_setState set)
    keep_outputs(d, b, &poses, state);
    warn_if_crushed(m, instance, b);
    ((SwInstance*)d->plugin_data[instance])->warned_off_track = 0;
  }
}

// drive.pi_step: each wheel's next command; the integral is updated in place.
static double pi_step(const SwBinding* b, double speed, double dt, int capped_by_traction, mjtNum* integral) {
  double error = b->target_mps - speed;
  double total = b->proportional * error + b->integral_gain * *integral;
  double per_wheel = total / (double)b->all_wheels;
  int capped = fabs(per_wheel) >= b->force_limit_n || capped_by_traction;
  if (!capped || (error < 0.0) == (per_wheel > 0.0)) *integral += error * dt;
  return smaller(larger(per_wheel, -b->force_limit_n), b->force_limit_n);
}

// An instance's advance evaluates the contact at the state reached: to record it, or to rebase its stages.
static int evaluates_at_advance(const SwBinding* b) {
  return b && b->bound && (b->commits || (b->radial && b->linear_stages));
}

// The radial tyre's base spans two steps (WongContact.step_end_forces): at the end of the first step it served, its
// prediction at the end of the last span having fitted, every wheel within SW_LINEAR_REACH_M of it.
static int extends_span(const SwBinding* b, const Poses* poses, const mjtNum* state) {
  if (!b->radial || !b->linear_stages || state[SW_STATE_HAS_BASE] == 0 || state[SW_STATE_SPAN_FITS] == 0) return 0;
  if (state[SW_STATE_BASE_SPAN] != 1 || state[SW_STATE_BASE_USES] != SW_LINEAR_STAGES) return 0;
  const mjtNum* base = state + SW_STATE_BASE;
  for (int64_t wheel = 0; wheel < b->wheels; wheel++) {
    if (!(fabs(poses->centre[wheel][0] - base[SW_BASE_X * SW_MAX_WHEELS + wheel]) <= SW_LINEAR_REACH_M)) return 0;
    if (!(fabs(poses->centre[wheel][2] - base[SW_BASE_Z * SW_MAX_WHEELS + wheel]) <= SW_LINEAR_REACH_M)) return 0;
  }
  return 1;
}

// The base's linearised fz of each wheel at the step end, where it served its whole span (WongContact._span_fits);
// returns the span, in steps, or 0 where there is none to check.
static double predict_at_step_end(const SwBinding* b, const Poses* poses, const mjtNum* state, double* predicted) {
  if (!b->radial || !b->linear_stages || state[SW_STATE_HAS_BASE] == 0) return 0.0;
  if (state[SW_STATE_BASE_USES] != SW_LINEAR_STAGES * state[SW_STATE_BASE_SPAN]) return 0.0;
  const mjtNum* base = state + SW_STATE_BASE;
  for (int64_t wheel = 0; wheel < b->wheels; wheel++) {
#define BASE(k) base[(k) * SW_MAX_WHEELS + wheel]
    double dx = poses->centre[wheel][0] - BASE(SW_BASE_X), dz = poses->centre[wheel][2] - BASE(SW_BASE_Z);
    predicted[wheel] = BASE(SW_BASE_FZ) + (BASE(SW_BASE_FZ_X) * dx + BASE(SW_BASE_FZ_Z) * dz);
#undef BASE
  }
  return state[SW_STATE_BASE_SPAN];
}

// Whether the full evaluation just made (b->output) is the prediction of a base that served `span` steps to within
// its tolerance: the linearisation error grows as the square of the span, one step's within a quarter of two's.
static int span_fits(const SwBinding* b, double span, const double* predicted) {
  double tolerance = SW_LINEAR_SPAN_TOLERANCE * (span * span) / (double)(SW_LINEAR_SPAN_STEPS * SW_LINEAR_SPAN_STEPS);
  for (int64_t wheel = 0; wheel < b->wheels; wheel++) {
    double fz = b->output[SW_FZ * b->wheels + wheel];
    if (!(fabs(fz - predicted[wheel]) / (fabs(fz) + SW_LINEAR_SPAN_FORCE_FLOOR_N) <= tolerance)) return 0;
  }
  return 1;
}

// A configured instance's wheel past either end of its track meets the ground and snow of the track's end, and
// leaves no rut there: one warning line a run (until compute sees the next start); the run goes on. (A bound
// instance's track window moves with the vehicle: snowcontact's step loop keeps the wheels on it.)
static void warn_if_off_track(const mjModel* m, int instance, SwInstance* self, const Poses* poses) {
  const SwBinding* b = &self->binding;
  double start = b->surface_x[0], end = b->surface_x[b->samples - 1];
  for (int64_t wheel = 0; wheel < b->wheels; wheel++) {
    double x = poses->centre[wheel][0];
    if (!(x < start || x > end)) continue;
    mju_warning("snowcontact.wong instance '%s': wheel '%s' left its track (x from %g to %g m) at x = %.3f m: "
                "beyond it the ground and snow are those at the track's end, and no rut is kept",
                sw_instance_name(m, instance), m->names + m->name_bodyadr[b->wheel_body[wheel]], start, end, x);
    self->warned_off_track = 1;
    return;
  }
}

static void advance(const mjModel* m, mjData* d, int instance) {
  if (!ready(m, d, instance)) return;
  SwInstance* self = (SwInstance*)d->plugin_data[instance];
  SwBinding* b = &self->binding;
  if (!evaluates_at_advance(b)) return;
  mjtNum* state = state_of(m, d, instance);
  // The wheels where integration took them; the outputs there are the next row's.
  Poses poses;
  if (!place(m, d, self, &poses)) {
    mj_kinematics(m, d);
    poses_of(b, d, &poses);
  }
  if (self->configured && !self->warned_off_track) warn_if_off_track(m, instance, self, &poses);
  int in_full = !extends_span(b, &poses, state);
  if (in_full) {
    // The next step's stages linearise about the state it starts from; the base it replaces is checked first.
    double predicted[SW_MAX_WHEELS];
    double span = predict_at_step_end(b, &poses, state, predicted);
    law(b, d, &poses, state, 0, 1, 0, 0, NULL);
    state[SW_STATE_SPAN_FITS] = span > 0.0 && span_fits(b, span, predicted);
  } else {  // the base serves this step's stages too: the outputs here are linearised about it, nothing pressed
    state[SW_STATE_BASE_SPAN] = SW_LINEAR_SPAN_STEPS;
    law(b, d, &poses, state, 1, 0, 0, 0, NULL);
  }
  if (!b->commits) return;
  // The point tyre's force without torque drive depends on the wheel's x and z and on the rut there: the next
  // step's first stage, at this state, may take the forces just found (at_kept_forces), given the rut they saw.
  int keeps_forces = !b->radial && !b->torque_drive;
  double seen[SW_MAX_WHEELS];
  for (int64_t wheel = 0; keeps_forces && wheel < b->wheels; wheel++) {
    seen[wheel] = rut_at(b, b->rut, poses.centre[wheel][0]);
  }
  if (in_full && state[SW_STATE_HAS_PREVIOUS] != 0 && b->rut_nodes > 0) commit(b, &poses, state);
  keep_outputs(d, b, &poses, state);
  for (int64_t wheel = 0; keeps_forces && wheel < b->wheels; wheel++) state[SW_STATE_KEPT_RUT + wheel] = seen[wheel];
  if (!b->torque_drive) return;
  // The driver acts once every track's outputs are in: in the last bound instance, for all of them.
  int last = instance;
  for (int i = instance + 1; i < m->nplugin; i++) {
    const SwBinding* other = binding(d, i);
    if (m->plugin[i] == g_slot && other && other->bound && other->commits) last = i;
  }
  if (last != instance) return;
  int saturated = 0, at_limit = 0, lead = -1;
  for (int i = 0; i < m->nplugin; i++) {
    const SwBinding* track = binding(d, i);
    if (m->plugin[i] != g_slot || !track || !track->bound || !track->commits) continue;
    if (lead < 0) lead = i;
    const mjtNum* s = state_of(m, d, i);
    for (int64_t wheel = 0; wheel < track->wheels; wheel++) {
      double traction = s[SW_STATE_OUTPUT + SW_TRACTION * SW_MAX_WHEELS + wheel];
      if (fabs(traction) < fabs(s[SW_STATE_COMMAND + wheel]) - 1e-9) saturated = 1;
      if (fabs(s[SW_STATE_COMMAND + wheel]) >= track->force_limit_n) at_limit = 1;
    }
  }
  // stepping.drive_at_limit of the step just taken: a vehicle stopped short of it is not stuck.
  state_of(m, d, lead)[SW_STATE_DRIVE_AT_LIMIT] = saturated || at_limit;
  mjtNum* integral = state_of(m, d, lead) + SW_STATE_INTEGRAL;
  double command = pi_step(b, d->qvel[b->travel_dof], m->opt.timestep, saturated, integral);
  for (int i = 0; i < m->nplugin; i++) {
    const SwBinding* track = binding(d, i);
    if (m->plugin[i] != g_slot || !track || !track->bound || !track->commits) continue;
    mjtNum* s = state_of(m, d, i);
    for (int64_t wheel = 0; wheel < track->wheels; wheel++) s[SW_STATE_COMMAND + wheel] = command;
  }
}

mjPLUGIN_LIB_INIT(snowcontact_wong) {
  mjpPlugin plugin;
  mjp_defaultPlugin(&plugin);
  plugin.name = "snowcontact.wong";
  plugin.capabilityflags |= mjPLUGIN_PASSIVE;
  static const char* keys[64];
  plugin.nattribute = sw_config_names(keys, 64);
  plugin.attributes = keys;
  plugin.nstate = nstate;
  plugin.init = init;
  plugin.destroy = destroy;
  plugin.reset = reset;
  plugin.compute = compute;
  plugin.advance = advance;
  g_slot = mjp_registerPlugin(&plugin);
}

// ---------------------------------------------------------------------------------------------------------
// Entry points for the tests: the rut presses and Wright omega alone, against their Python references.

double snowcontact_wong_wright_omega(double x) { return wright_omega(x); }

double snowcontact_wong_sum_within(const double* v, int64_t count, int64_t first, int64_t end) {
  double total;
  sums_within(v, count, 1, count, first, end, &total);
  return total;
}

static SwBinding rut_layout(int64_t count, int64_t first_node, double start, double spacing) {
  SwBinding b;
  memset(&b, 0, sizeof b);
  b.rut_nodes = count;
  b.rut_first = first_node;
  b.rut_start = start;
  b.rut_spacing = spacing;
  return b;
}

int snowcontact_wong_commit_nodes(double* nodes, int64_t count, int64_t first_node, double start, double spacing,
                                  double x0, double x1, double sinkage0, double sinkage1) {
  SwBinding b = rut_layout(count, first_node, start, spacing);
  int64_t first, last;
  return commit_nodes(&b, &nodes, 1, x0, x1, sinkage0, sinkage1, &first, &last);
}

int snowcontact_wong_press_nodes(double* nodes, int64_t count, int64_t first_node, double start, double spacing,
                                 const double* column_x, const double* column_sinkage, int64_t columns) {
  SwBinding b = rut_layout(count, first_node, start, spacing);
  double* room = (double*)malloc(sizeof(double) * 2 * (size_t)(columns > 0 ? columns : 1));
  int64_t first, last;
  int pressed =
      room ? press_nodes(&b, &nodes, 1, column_x, column_sinkage, 0, columns, room, room + columns, &first, &last) : -1;
  free(room);
  return pressed;
}

// The config keys in the order MuJoCo stores their values (mjModel.plugin_attr), for snowcontact to read.
const char* snowcontact_wong_config_key(int index) {
  const char* names[64];
  int count = sw_config_names(names, 64);
  return index >= 0 && index < count ? names[index] : NULL;
}
