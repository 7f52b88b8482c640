// Impedance2R's force-control laws as one MuJoCo engine plugin ("impedance2r.laws").
//
// setup.py compiles this file when the package is installed, against the headers of the
// mujoco wheel; controllers/native/__init__.py loads the library, which registers the plugin.
// A model carries one instance of it (<extension><plugin plugin="impedance2r.laws">), and each
// simulation its own state row in mjData.plugin_state: a header (law, rates, sensor and arm
// model), the law's parameters per phase, and the law's state. A row without the magic number
// in u[0] is inert (a freshly reset simulation, unless the instance's config "state" sets it).
//
// MuJoCo calls the plugin in every forward pass (mj_step, mj_step1, mj_forward, mujoco.batch),
// as a passive force (which it does not add). The law runs at the control rate: on the first
// physics step of each control period it reads the sensors, computes the joint torques and
// holds them (zero-order hold) in ctrl until the next period. A repeated call at the same
// physics step (mj_forward for rendering, a reset) changes nothing. After each step's
// integration MuJoCo calls it once more (advance): in an env's row (U_FRAME > 0) it computes
// the tip's kinematics at the state an env step ends in (laws_advance, below).
//
// Sensing, per control period (all seeded, counter-based: the same seed gives the same
// noise whatever the batch position or thread count):
//   joints   q_hat = round(q / quantum) quantum      (encoders; quantum 0: exact q)
//            v_hat = lowpass((q_hat - q_hat_prev) / Tc)  (measured arm) or qdot (ideal)
//   force    f_hat = sat(bias + lowpass(Fn delayed by L periods) + noise)   (F/T sensor)
//   torque   tau  += N(0, sigma) per joint per period                       (motor noise)
// Fn is the contact sensor's normal force of the previous physics step: what a sensor
// sampled before this step's command can have seen.
//
// Laws (P = the parameters of the current phase; e = x_d - x_hat, n the wall normal, t its
// upward tangent, F_d the target force, integrals advanced after use, as MuJoCo's <pid>):
//   0 impedance        F = k e + b de + i int(e) + F_d n                  (paper, Eq. 7 + 11)
//   1 wall_impedance   F = n (kn en + bn den + in int en) + t (kt et + bt det + it int et) + F_d n
//   2 force_impedance  F = k e + b de + n (F_d + kf (F_d - f_hat) + if int(F_d - f_hat))
//                      (parallel force/position control: PD position loop, PI force loop)
//   3 admittance       ms s'' + bs s' + ks s = f_hat - F_d (s along -n), x_r = x_d - s n,
//                      F = kp (x_r - x_hat) + kd (xdot_r - xdot_hat); (s, s') advanced by the
//                      filter's exact zero-order-hold matrices, precomputed in Python
//   4 impedance_force_pi  F = k e + b de + i int(e) + n (F_d + kf (F_d - f_hat) + if int(F_d - f_hat))
//   tau = J(q_hat)^T F + tau_ff   (mode 2: tau = tau_ff + an external torque), tau_ff one of
//   0 gravity          g_model(q_hat), the controller's arm model (no payload)
//   1 bias             qfrc_bias = c(q, qdot) + g(q) of the true model (ideal arm only)
//   2 computed_torque  M(q) qddot_d + qfrc_bias (ideal arm only)
//   3 desired          the inverse dynamics of the desired path (open loop)
// The reference table (m->numeric) holds per physics step: x_d (2), xdot_d (2), F_d, the
// desired joint acceleration qddot_d (2) and the desired path's inverse dynamics (2).
#include <math.h>
#include <stdint.h>
#include <string.h>

#include <mujoco/mjdata.h>
#include <mujoco/mjmodel.h>

#define MAGIC 20261216.0

// header
#define U_MAGIC 0
#define U_LAW 1
#define U_NPARAM 2
#define U_NPHASE 3
#define U_DEC 4
#define U_LAST 5
#define U_SEED 6
#define U_MEASURED 7
#define U_QUANTUM 8
#define U_VALPHA 9
#define U_TNOISE 10
#define U_FT_NOISE 11
#define U_FT_BIAS 12
#define U_FT_ALPHA 13
#define U_FT_LAT 14
#define U_FT_RANGE 15
#define U_L1 16
#define U_L2 17
#define U_M1 18
#define U_M2 19
#define U_G 20
#define U_NX 21
#define U_NY 22
#define U_T1 23
#define U_T2 24
#define U_FADR 25
#define U_REFADR 26
#define U_NREF 27
#define U_CTRL0 28
#define U_CTRL1 29
#define U_MODE 30
#define U_OFFX 31
#define U_OFFY 32
#define U_EXTRA0 33
#define U_EXTRA1 34
#define U_PAYLOAD_MODEL 35
#define U_FF 36
#define U_SEED_HI 37  // the seed's high 32 bits (U_SEED holds the low 32)
#define U_FRAME 38    // an env's frame_skip: the tip's kinematics after each frame (laws_advance)
// state
#define S_TAU0 40
#define S_TAU1 41
#define S_QPREV0 42
#define S_QPREV1 43
#define S_HAVEPREV 44
#define S_V0 45
#define S_V1 46
#define S_INT0 47
#define S_INT1 48
#define S_FINT 49
#define S_FFILT 50
#define S_FMEAS 51
#define S_XC 52
#define S_VC 53
#define S_FTHEAD 54
#define S_STEP 55
#define S_FTRUE 56
#define S_G0 57
#define S_G1 58
#define S_TN0 59
#define S_TN1 60
#define S_QHAT0 61
#define S_QHAT1 62
#define S_KIN 63  // the physics step whose kinematics laws_advance computed last
#define S_FTBUF 64
#define FTBUF_LEN 64
// parameters: NPHASE x NPARAM from here
#define P_BASE 128
#define NPARAM_MAX 16
#define NPHASE_MAX 3
// 8 slots a Python law may keep between updates
#define S_PY (P_BASE + NPARAM_MAX * NPHASE_MAX)
#define USERDATA_SIZE (S_PY + 8)
#define REF_COLS 9

// Python reads the layout from here: one source of truth.
int impedance2r_layout(int which) {
  switch (which) {
    case 0: return USERDATA_SIZE;
    case 1: return P_BASE;
    case 2: return NPARAM_MAX;
    case 3: return FTBUF_LEN;
    case 4: return REF_COLS;
    default: return -1;
  }
}

double impedance2r_magic(void) { return MAGIC; }

// --- Deterministic elementary functions ---------------------------------------------------
// glibc picks sin, cos and log at load time by CPU (FMA/AVX2 variants differ in the last ulp),
// and the closed loop of the realistic arm amplifies a last-ulp difference into 1e-4..1e-3 of
// f_obj (docs/reproducibility.md). These use only IEEE-754 +, -, *, / and sqrt (correctly
// rounded everywhere), so the law computes the same bits on every x86-64 or ARM CPU. They are
// fdlibm's algorithms (Sun Microsystems, 1993: k_sin.c, k_cos.c, e_log.c) with its minimax
// coefficients, to within about 1 ulp of the exact value on the ranges used here (|x| < 1e5);
// sin and cos are bit for bit controllers/detmath.py's, which the Python side uses upstream
// (tests/test_detmath.py checks both against libm and against each other). The build flags
// (-ffp-contract=off, no -ffast-math) keep the compiler from fusing or reordering them.
static double det_sin_kernel(double x) {  // |x| <= pi/4
  const double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
               S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
               S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  const double z = x * x, v = z * x;
  const double r = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
  return x + v * (S1 + z * r);
}

static double det_cos_kernel(double x) {  // |x| <= pi/4
  const double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
               C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
               C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const double z = x * x;
  const double r = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
  const double hz = 0.5 * z, w = 1.0 - hz;
  return w + (((1.0 - w) - hz) + z * r);
}

// x = n pi/2 + r, |r| <= pi/4, by Cody-Waite with pi/2 in four parts (fdlibm's pio2_1..3 of
// 33 bits each, so n * pio2_k is exact for |n| < 2^20, and the tail pio2_3t).
static double det_reduce(double x, long* quadrant) {
  const double invpio2 = 6.36619772367581382433e-01;
  const double pio2_1 = 1.57079632673412561417e+00, pio2_2 = 6.07710050630396597660e-11,
               pio2_3 = 2.02226624871116645580e-21, pio2_3t = 8.47842766036889956997e-32;
  const double n = floor(x * invpio2 + 0.5);  // as controllers.detmath (not lround's ties)
  *quadrant = (long)n;
  return (((x - n * pio2_1) - n * pio2_2) - n * pio2_3) - n * pio2_3t;
}

// sin and cos of one angle from one reduction (the kinematics need both of each angle).
static void det_sincos(double x, double* s, double* c) {
  long n;
  const double r = det_reduce(x, &n);
  const double ks = det_sin_kernel(r), kc = det_cos_kernel(r);
  switch (n & 3) {
    case 0: *s = ks; *c = kc; break;
    case 1: *s = kc; *c = -ks; break;
    case 2: *s = -ks; *c = -kc; break;
    default: *s = -kc; *c = ks; break;
  }
}

static double det_sin(double x) {
  double s, c;
  det_sincos(x, &s, &c);
  return s;
}

static double det_cos(double x) {
  double s, c;
  det_sincos(x, &s, &c);
  return c;
}

// log(x) for finite x > 0: x = 2^k (1 + f) with sqrt(2)/2 <= 1 + f < sqrt(2), then
// log(1 + f) = f - f^2/2 + s (f^2/2 + R(s^2)), s = f / (2 + f) (fdlibm's e_log.c).
static double det_log(double x) {
  const double ln2_hi = 6.93147180369123816490e-01, ln2_lo = 1.90821492927058770002e-10;
  const double Lg1 = 6.666666666666735130e-01, Lg2 = 3.999999999940941908e-01,
               Lg3 = 2.857142874366239149e-01, Lg4 = 2.222219843214978396e-01,
               Lg5 = 1.818357216161805012e-01, Lg6 = 1.531383769920937332e-01,
               Lg7 = 1.479819860511658591e-01;
  uint64_t bits;
  memcpy(&bits, &x, sizeof bits);
  int k = (int)((bits >> 52) & 0x7ff) - 1023;
  if (k == -1023) {  // subnormal: scale into the normal range first
    x *= 18014398509481984.0;  // 2^54
    memcpy(&bits, &x, sizeof bits);
    k = (int)((bits >> 52) & 0x7ff) - 1023 - 54;
  }
  bits = (bits & 0x000fffffffffffffULL) | 0x3ff0000000000000ULL;  // mantissa in [1, 2)
  double m;
  memcpy(&m, &bits, sizeof m);
  if (m > 1.41421356237309504880) {
    m *= 0.5;
    k += 1;
  }
  const double f = m - 1.0, s = f / (2.0 + f), z = s * s, w = z * z;
  const double t1 = w * (Lg2 + w * (Lg4 + w * Lg6));
  const double t2 = z * (Lg1 + w * (Lg3 + w * (Lg5 + w * Lg7)));
  const double R = t1 + t2, hfsq = 0.5 * f * f, dk = (double)k;
  return dk * ln2_hi - ((hfsq - (s * (hfsq + R) + dk * ln2_lo)) - f);
}

double impedance2r_sin(double x) { return det_sin(x); }
double impedance2r_cos(double x) { return det_cos(x); }
double impedance2r_log(double x) { return det_log(x); }

// splitmix64: a counter-based stream, so the noise of period k does not depend on the calls
// before it (the batch may run simulations in any order).
static uint64_t splitmix64(uint64_t z) {
  z += 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// A standard normal for (seed, period, channel), Box-Muller on two 53-bit uniforms.
double impedance2r_normal(uint64_t seed, double period, int channel) {
  uint64_t key = splitmix64((uint64_t)seed) ^ splitmix64(((uint64_t)period << 3) | (uint64_t)channel);
  uint64_t a = splitmix64(key), b = splitmix64(key ^ 0xD1B54A32D192ED03ULL);
  double u1 = ((double)(a >> 11) + 1.0) * (1.0 / 9007199254740992.0);  // (0, 1]
  double u2 = (double)(b >> 11) * (1.0 / 9007199254740992.0);          // [0, 1)
  return sqrt(-2.0 * det_log(u1)) * det_cos(6.283185307179586 * u2);
}

// The 64-bit seed of a simulation: two exact doubles, so every seed in [0, 2^64) is its own.
static uint64_t seed_of(const double* u) {
  return ((uint64_t)u[U_SEED_HI] << 32) | (uint64_t)u[U_SEED];
}

static void control_update(const mjModel* m, mjData* d, double* u, long idx) {
  const double tc = m->opt.timestep * u[U_DEC];
  const double l1 = u[U_L1], l2 = u[U_L2];
  const double nx = u[U_NX], ny = u[U_NY], tx = -ny, ty = nx;
  const long period = idx / (long)u[U_DEC];

  // --- joints ---
  double q0 = d->qpos[0], q1 = d->qpos[1], v0, v1;
  if (u[U_QUANTUM] > 0) {
    q0 = round(q0 / u[U_QUANTUM]) * u[U_QUANTUM];
    q1 = round(q1 / u[U_QUANTUM]) * u[U_QUANTUM];
  }
  if (u[U_MEASURED] > 0) {
    if (u[S_HAVEPREV] == 0) {
      u[S_QPREV0] = q0;
      u[S_QPREV1] = q1;
      u[S_HAVEPREV] = 1;
    }
    double r0 = (q0 - u[S_QPREV0]) / tc, r1 = (q1 - u[S_QPREV1]) / tc;
    u[S_QPREV0] = q0;
    u[S_QPREV1] = q1;
    u[S_V0] += u[U_VALPHA] * (r0 - u[S_V0]);
    u[S_V1] += u[U_VALPHA] * (r1 - u[S_V1]);
    v0 = u[S_V0];
    v1 = u[S_V1];
  } else {
    v0 = u[S_V0] = d->qvel[0];
    v1 = u[S_V1] = d->qvel[1];
  }

  // --- force sensor ---
  const int fadr = (int)u[U_FADR];
  double f_true = d->sensordata[fadr] > 0 ? d->sensordata[fadr + 1] : 0.0;
  if (idx == 0) f_true = 0.0;  // no step has run yet: sensordata is not this simulation's
  u[S_FTRUE] = f_true;
  int lat = (int)u[U_FT_LAT];
  double f_late = f_true;
  if (lat > 0) {
    int head = (int)u[S_FTHEAD];
    f_late = u[S_FTBUF + (head + FTBUF_LEN - lat) % FTBUF_LEN];  // L periods ago (0 before)
    u[S_FTBUF + head] = f_true;
    u[S_FTHEAD] = (head + 1) % FTBUF_LEN;
  }
  u[S_FFILT] += u[U_FT_ALPHA] * (f_late - u[S_FFILT]);
  double f_hat = u[S_FFILT] + u[U_FT_BIAS];
  if (u[U_FT_NOISE] > 0) f_hat += u[U_FT_NOISE] * impedance2r_normal(seed_of(u), period, 2);
  if (u[U_FT_RANGE] > 0) f_hat = fmin(fmax(f_hat, -u[U_FT_RANGE]), u[U_FT_RANGE]);
  u[S_FMEAS] = f_hat;

  // --- kinematics of the controller's arm model at the reading ---
  double s1, c1, s12, c12;
  det_sincos(q0, &s1, &c1);
  det_sincos(q0 + q1, &s12, &c12);
  const double x0 = l1 * c1 + l2 * c12, x1 = l1 * s1 + l2 * s12;
  const double j00 = -l1 * s1 - l2 * s12, j01 = -l2 * s12, j10 = l1 * c1 + l2 * c12, j11 = l2 * c12;
  const double xd0 = j00 * v0 + j01 * v1, xd1 = j10 * v0 + j11 * v1;
  const double gm = u[U_G];
  double g1 = gm * (u[U_M1] * 0.5 * l1 * c1 + u[U_M2] * (l1 * c1 + 0.5 * l2 * c12) +
                          u[U_PAYLOAD_MODEL] * (l1 * c1 + l2 * c12));
  double g2 = gm * (u[U_M2] * 0.5 * l2 * c12 + u[U_PAYLOAD_MODEL] * l2 * c12);
  u[S_QHAT0] = q0;
  u[S_QHAT1] = q1;
  u[S_G0] = g1;
  u[S_G1] = g2;

  // --- reference at this period's first physics step ---
  const int nref = (int)u[U_NREF];
  const long row = idx < nref ? idx : nref - 1;
  const double* ref = m->numeric_data + (int)u[U_REFADR] + REF_COLS * row;
  double r0 = ref[0], r1 = ref[1];
  const double rv0 = ref[2], rv1 = ref[3], fd = ref[4];
  if (u[U_MODE] == 1) {
    r0 += u[U_OFFX];
    r1 += u[U_OFFY];
  }
  const double e0 = r0 - x0, e1 = r1 - x1, de0 = rv0 - xd0, de1 = rv1 - xd1;
  const int ff = (int)u[U_FF];
  if (ff == 1 || ff == 2) {  // the true model's bias, current at the callback (after fwdVelocity)
    g1 = d->qfrc_bias[0];
    g2 = d->qfrc_bias[1];
    if (ff == 2) {  // + M qddot_d, summed in the order of controllers.feedforward.mass_times
      const double v[2] = {ref[5], ref[6]};
      double out[2] = {0.0, 0.0};
      for (int i = 0; i < 2; i++) {
        for (int adr = m->M_rowadr[i]; adr < m->M_rowadr[i] + m->M_rownnz[i]; adr++) {
          const int j = m->M_colind[adr];
          out[i] += d->M[adr] * v[j];
          if (j != i) out[j] += d->M[adr] * v[i];
        }
      }
      g1 = out[0] + g1;
      g2 = out[1] + g2;
    }
  } else if (ff == 3) {
    g1 = ref[7];
    g2 = ref[8];
  }

  double tau0, tau1;
  if (u[U_MODE] == 2) {  // torque mode: no law, the tracking-error integral still advances
    u[S_INT0] += e0 * tc;
    u[S_INT1] += e1 * tc;
    tau0 = g1 + u[U_EXTRA0];
    tau1 = g2 + u[U_EXTRA1];
  } else {
    const double t = idx * m->opt.timestep;
    const int phase = u[U_NPHASE] > 1 ? (t >= u[U_T1]) + (t >= u[U_T2]) : 0;
    const double* p = u + P_BASE + phase * (int)u[U_NPARAM];
    double f0 = 0, f1 = 0;
    const int law = (int)u[U_LAW];
    if (law == 0 || law == 4) {
      f0 = p[0] * e0 + p[1] * de0 + p[2] * u[S_INT0] + fd * nx;
      f1 = p[0] * e1 + p[1] * de1 + p[2] * u[S_INT1] + fd * ny;
      u[S_INT0] += e0 * tc;
      u[S_INT1] += e1 * tc;
      if (law == 4) {
        const double ef = fd - f_hat;
        const double extra = p[3] * ef + p[4] * u[S_FINT];
        f0 += extra * nx;
        f1 += extra * ny;
        u[S_FINT] += ef * tc;
      }
    } else if (law == 1) {
      const double en = nx * e0 + ny * e1, et = tx * e0 + ty * e1;
      const double den = nx * de0 + ny * de1, det = tx * de0 + ty * de1;
      const double fn = p[0] * en + p[1] * den + p[2] * u[S_INT0] + fd;
      const double ft = p[3] * et + p[4] * det + p[5] * u[S_INT1];
      f0 = fn * nx + ft * tx;
      f1 = fn * ny + ft * ty;
      u[S_INT0] += en * tc;  // the integral in the wall frame: (normal, tangential)
      u[S_INT1] += et * tc;
    } else if (law == 2) {
      // Parallel control: a PD position loop (no integral: the force integral alone acts
      // along n at steady state) beside a PI force loop on n with the force feedforward.
      const double ef = fd - f_hat;
      const double fn = fd + p[2] * ef + p[3] * u[S_FINT];
      f0 = p[0] * e0 + p[1] * de0 + fn * nx;
      f1 = p[0] * e1 + p[1] * de1 + fn * ny;
      u[S_FINT] += ef * tc;
      u[S_INT0] += e0 * tc;  // not used by the law: the env observes the tracking integral
      u[S_INT1] += e1 * tc;
    } else if (law == 3) {
      // Virtual mass-spring-damper on s (m): the force error pushes the reference into the
      // wall (s < 0) until the measured force equals F_d. (s, s') advance over the period by
      // the exact zero-order hold of the filter, z' = Ad z + Bd (f_hat - fd): Ad, Bd are this
      // phase's 6 slots after all phases' parameters (controllers/laws/admittance.py).
      const double* z = u + P_BASE + (int)u[U_NPHASE] * (int)u[U_NPARAM] + 6 * phase;
      const double ef = f_hat - fd, xc = u[S_XC], vc = u[S_VC];
      u[S_XC] = z[0] * xc + z[1] * vc + z[4] * ef;
      u[S_VC] = z[2] * xc + z[3] * vc + z[5] * ef;
      const double xr0 = r0 - u[S_XC] * nx, xr1 = r1 - u[S_XC] * ny;
      const double vr0 = rv0 - u[S_VC] * nx, vr1 = rv1 - u[S_VC] * ny;
      f0 = p[3] * (xr0 - x0) + p[4] * (vr0 - xd0);
      f1 = p[3] * (xr1 - x1) + p[4] * (vr1 - xd1);
      u[S_INT0] += e0 * tc;
      u[S_INT1] += e1 * tc;
    }
    tau0 = j00 * f0 + j10 * f1 + g1;
    tau1 = j01 * f0 + j11 * f1 + g2;
  }
  u[S_TN0] = u[S_TN1] = 0.0;
  if (u[U_TNOISE] > 0) {
    u[S_TN0] = u[U_TNOISE] * impedance2r_normal(seed_of(u), period, 0);
    u[S_TN1] = u[U_TNOISE] * impedance2r_normal(seed_of(u), period, 1);
  }
  tau0 += u[S_TN0];
  tau1 += u[S_TN1];
  u[S_TAU0] = tau0;
  u[S_TAU1] = tau1;
  u[S_STEP] = (double)period;
}

// ---------------------------------------------------------------------------------------------
// The engine plugin: registration, state and the entry point. Everything above is the law.
#include <stdlib.h>
#include <string.h>

#include <mujoco/mjplugin.h>
#include <mujoco/mujoco.h>

#define PLUGIN_NAME "impedance2r.laws"

// The one config attribute: "state", up to USERDATA_SIZE numbers that every reset writes into
// the row (the rest zero). Without it a reset leaves the row zero, so the law is inert until
// the caller writes the row (what controllers/native and envs/engine do); an exported model
// carries its whole initial row here, so it runs its law in any process that loads the plugin.
static const char* const kAttributes[] = {"state"};

// The MuJoCo version of the headers this library was compiled against (checked at load).
int impedance2r_mujoco_version(void) { return mjVERSION_HEADER; }

const char* impedance2r_plugin_name(void) { return PLUGIN_NAME; }

// Parses the instance's "state" into out (if not NULL): the count, or -1 if it is malformed.
static int parse_state(const mjModel* m, int instance, mjtNum* out) {
  const char* s = mj_getPluginConfig(m, instance, "state");
  if (!s) return 0;
  int n = 0;
  for (;;) {
    while (*s == ' ' || *s == '\t' || *s == '\n' || *s == '\r' || *s == ',') s++;
    if (!*s) return n;
    char* end;
    const double v = strtod(s, &end);
    if (end == s || n == USERDATA_SIZE || !isfinite(v)) return -1;
    if (out) out[n] = v;
    n++;
    s = end;
  }
}

static int laws_nstate(const mjModel* m, int instance) {
  (void)m;
  (void)instance;
  return USERDATA_SIZE;
}

static int laws_init(const mjModel* m, mjData* d, int instance) {
  if (parse_state(m, instance, NULL) < 0) {
    mju_warning("impedance2r.laws: config 'state' must be at most %d finite numbers",
                USERDATA_SIZE);
    return -1;
  }
  d->plugin_data[instance] = 0;  // no memory outside plugin_state: batches may share an mjData
  return 0;
}

static void laws_reset(const mjModel* m, mjtNum* plugin_state, void* plugin_data, int instance) {
  (void)plugin_data;
  memset(plugin_state, 0, sizeof(mjtNum) * USERDATA_SIZE);
  parse_state(m, instance, plugin_state);
}

// Called by mj_passive inside mj_fwdVelocity: after the positions, mass matrix and velocities,
// before the actuators read ctrl, where mjcb_control ran. qfrc_bias is computed after
// mj_passive, so the feedforward that reads it computes it first (the same mj_rne call, on the
// same inputs: bit for bit what the velocity stage then writes again; the model has no tendon).
static void laws_compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  (void)capability_bit;
  double* u = d->plugin_state + m->plugin_stateadr[instance];
  if (u[U_MAGIC] != MAGIC) return;
  const long idx = lround(d->time / m->opt.timestep);
  const long dec = (long)u[U_DEC];
  if (idx % dec == 0 && (double)idx != u[U_LAST]) {
    if (u[U_FF] == 1 || u[U_FF] == 2) mj_rne(m, d, 0, d->qfrc_bias);
    control_update(m, d, u, idx);
    u[U_LAST] = (double)idx;
  }
  d->ctrl[(int)u[U_CTRL0]] = u[S_TAU0];
  d->ctrl[(int)u[U_CTRL1]] = u[S_TAU1];
}

// Called by mj_step after it integrated the state. An env (envs/core.py) observes the tip's
// position and Jacobian at the state an env step of U_FRAME physics steps ends in, while
// mj_step leaves the derived fields at the state before its integration: the env would run a
// whole position pass (collision, mass matrix, constraints) only to read them. So after a
// physics step whose index is a multiple of U_FRAME, the plugin computes just what the
// observation reads, mj_kinematics and mj_comPos at the new qpos (the same functions, on the
// same qpos, as that pass: the same bits), and stamps S_KIN. The next mj_step recomputes every
// derived field from qpos before it reads any, so the physics does not change. U_FRAME 0 (the
// optimizer's rollouts, a reset row): nothing.
static void laws_advance(const mjModel* m, mjData* d, int instance) {
  double* u = d->plugin_state + m->plugin_stateadr[instance];
  if (u[U_MAGIC] != MAGIC || !(u[U_FRAME] >= 1)) return;
  const long idx = lround(d->time / m->opt.timestep);
  if (idx % (long)u[U_FRAME] != 0) return;
  mj_kinematics(m, d);
  mj_comPos(m, d);
  u[S_KIN] = (double)idx;
}

mjPLUGIN_LIB_INIT(impedance2r_laws) {
  mjpPlugin plugin;
  mjp_defaultPlugin(&plugin);
  plugin.name = PLUGIN_NAME;
  plugin.capabilityflags = mjPLUGIN_PASSIVE;
  plugin.nattribute = sizeof(kAttributes) / sizeof(kAttributes[0]);
  plugin.attributes = kAttributes;
  plugin.nstate = laws_nstate;
  plugin.init = laws_init;
  plugin.reset = laws_reset;
  plugin.compute = laws_compute;
  plugin.advance = laws_advance;
  mjp_registerPlugin(&plugin);
}
