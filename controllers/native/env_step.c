/* The per-step arithmetic of Impedance2R-v0's env (envs/core.py, EnvCore), compiled.
 *
 * EnvCore steps N simulations on one mujoco.batch; after each rollout of frame_skip physics
 * steps, these functions do what a step needs outside MuJoCo, for the envs of the call, in one
 * pass: the reward's force sensor, the first contact, the episode record, Eq. 12's sums over
 * the objective window, the force limit, the cheap and the full health test and the tip's
 * position and Jacobian from the bound kinematics (env_frame; env_kinematics alone after a
 * reset); the observation of every env (env_observe). Every number is computed in the order EnvCore documents, with
 * + - * / and comparisons only (built with -ffp-contract=off: no FMA), so it does not depend
 * on N, on an env's position in the batch or on the CPU.
 *
 * The layout (which arrays, their strides, the constants) is filled once by EnvCore in a
 * ctypes Structure that mirrors env_layout field for field.
 */
#include <math.h>
#include <pthread.h>
#include <stdint.h>

#include <mujoco/mujoco.h>

#define CHAIN_MAX 8

typedef struct {
  /* sizes and constants */
  int64_t nmax;   /* the scenario grid's longest episode; the record's spare column */
  int64_t fs;     /* physics steps per env step */
  int64_t nsd;    /* sensordata per physics step */
  int64_t c_col;  /* wall_contact: [c_col] found, [c_col + 1] normal force */
  int64_t p_col;  /* tip_pos: [p_col], [p_col + 1] */
  int64_t nq, nv;
  int64_t check_every;
  int64_t episode_window; /* 1: the reward window starts at t = 0, 0: at the first contact */
  int64_t has_limit, terminate_on_limit;
  int64_t site, root, nchain;
  int64_t chain[CHAIN_MAX];
  int64_t s_fmeas, s_int0, s_kin; /* columns of the law's row */
  int64_t nwarn, warn_mask;         /* MuJoCo's warnings: how many, those that mean divergence */
  double dt, max_speed, force_limit, limit_scale; /* limit_scale = -penalty * dt */
  /* per env (index i) */
  int64_t *step, *n_steps, *contact, *ref_row, *phase_steps; /* phase_steps: (2, N) */
  double *fs_value, *alpha, *weight, *fn_last, *fn_sensor_last, *tip, *jac;
  uint8_t *ideal, *found_last, *pos_pending;
  double *ref, *obs_ref; /* (R, nmax, 5), (R, nmax + 1, 5) */
  double *rec_fn, *rec_x;
  uint8_t *rec_contact;
  /* the batch's bound arrays, rows of env i at i * stride (in doubles) */
  double *time, *qpos, *qvel, *law, *site_xpos, *subtree_com, *cdof;
  int64_t time_s, qpos_s, qvel_s, law_s, site_xpos_s, subtree_com_s, cdof_s;
  int64_t nenv;
  const int32_t* warning; /* (N, nwarn, 2): mjData.warning's (lastinfo, number) per env */
  /* the action's map into the law's row: mode 0 gains (lo + (a + 1) / 2 span into the
   * parameters at act_col), 1 offset and 2 torque (a * act_scale into act_col, act_col + 1) */
  int64_t act_mode, act_dim, act_col;
  double act_scale;
  const double *act_lo, *act_span;
} env_layout;

/* Env i's tip position and Jacobian from the bound site_xpos, subtree_com and cdof at its
 * current kinematics: mj_jac's arithmetic (cdof_lin + cdof_ang x (point - com) per dof of the
 * tip's chain), mj_jacSite's bits. */
static void tip_kinematics(const env_layout* L, int64_t i) {
  const double* p = L->site_xpos + i * L->site_xpos_s + 3 * L->site;
  const double* com = L->subtree_com + i * L->subtree_com_s + 3 * L->root;
  const double off[3] = {p[0] - com[0], p[1] - com[1], p[2] - com[2]};
  double j[2][2] = {{0.0, 0.0}, {0.0, 0.0}};
  for (int64_t m = 0; m < L->nchain; m++) {
    const int64_t dof = L->chain[m];
    if (dof >= 2) continue; /* the observation's Jacobian: the arm's two joints */
    const double* cd = L->cdof + i * L->cdof_s + 6 * dof;
    j[0][dof] = cd[3] + (cd[1] * off[2] - cd[2] * off[1]);
    j[1][dof] = cd[4] + (cd[2] * off[0] - cd[0] * off[2]);
  }
  double* out = L->jac + 4 * i;
  out[0] = j[0][0];
  out[1] = j[0][1];
  out[2] = j[1][0];
  out[3] = j[1][1];
  L->tip[2 * i] = p[0];
  L->tip[2 * i + 1] = p[1];
}

/* The tip's position and Jacobian of envs ids[r], r < k (tip_kinematics). */
void impedance2r_env_kinematics(const env_layout* L, int64_t k, const int64_t* ids) {
  for (int64_t r = 0; r < k; r++) tip_kinematics(L, ids[r]);
}

/* Rows of a call's info blocks (EnvCore.step's StepResult; (rows, k), row-major): */
enum { F_REWARD, F_POS, F_FORCE, F_LIMIT, F_DIV, F_FN, F_FD, F_FNS, F_TIME, F_PHASE, F_ROWS };
enum { B_CONTACT, B_WINDOW, B_OVER, B_DIVERGED, B_TERMINATED, B_ROWS };
/* and of the internal flags (rows, k): */
enum { G_DIVERGING, G_GRID_END, G_STALE, G_ROWS };

/* The info entries of env i (entry r of a call of k) that follow from its state: fn, f_d,
 * fn_sensor and time, the phase (row F_PHASE holds int64) and whether the reward window is
 * open, at its last physics step (EnvCore.infos). */
static void env_info(const env_layout* L, int64_t i, int64_t r, int64_t k, double* F,
                     uint8_t* B) {
  int64_t* phase = (int64_t*)(F + F_PHASE * k);
  const int64_t step = L->step[i], n = L->n_steps[i], cols = L->nmax + 1;
  const int64_t last = step - 1 > 0 ? step - 1 : 0;
  F[F_FN * k + r] = L->fn_last[i];
  F[F_FD * k + r] = L->obs_ref[(L->ref_row[i] * cols + (last < n ? last : n)) * 5 + 4];
  F[F_FNS * k + r] = L->fn_sensor_last[i];
  F[F_TIME * k + r] = L->time[i * L->time_s];
  phase[r] = (int64_t)(last >= L->phase_steps[i]) + (int64_t)(last >= L->phase_steps[L->nenv + i]);
  B[B_WINDOW * k + r] = (uint8_t)(L->contact[i] >= 0 && L->contact[i] < step);
}

/* env_info of the envs ids[r], r < k (a reset's infos). */
void impedance2r_env_info(const env_layout* L, int64_t k, const int64_t* ids, double* F,
                          uint8_t* B) {
  for (int64_t r = 0; r < k; r++) env_info(L, ids[r], r, k, F, B);
}

/* The frame of frame_skip physics steps just rolled out, for env ids[r], r < k: sd is
 * (k, fs, nsd), fn a scratch (k, fs). Writes the env's state (step, contact, force sensor,
 * last force and contact, the record) and per env of the call its info blocks before
 * divergence, F (F_ROWS, k) and B (B_ROWS, k): the reward and its terms, fn, f_d, fn_sensor,
 * time, the phase, whether it touched, its window, whether the force limit was exceeded,
 * diverged (0), terminated by the limit; and its flags G (G_ROWS, k): whether it diverged
 * (the cheap test asked for the full one, envs.health.healthy, which failed, or MuJoCo warned
 * of a bad state), whether the episode's grid ends in this frame, whether the env still needs
 * a position pass (stale). counts gets how many envs diverged, are stale, and end
 * (terminated or at the grid's end).
 *
 * An env with a finite state gets its tip kinematics here when the plugin computed them at
 * this frame's last step (laws.c's laws_advance, stamp S_KIN); otherwise (MuJoCo reset the
 * simulation meanwhile) it is stale: the caller runs the position pass and env_kinematics.
 * A non-finite state keeps its last kinematics. */
void impedance2r_env_frame(const env_layout* L, int64_t k, const int64_t* ids, const double* sd,
                           double* fn, double* F, uint8_t* B, uint8_t* G, int64_t* counts) {
  const int64_t fs = L->fs, nsd = L->nsd, nmax = L->nmax, cols = L->nmax + 1;
  int64_t n_diverging = 0, n_stale = 0, n_end = 0;
  for (int64_t r = 0; r < k; r++) {
    const int64_t i = ids[r];
    const double* s = sd + r * fs * nsd;
    double* f = fn + r * fs;
    const int64_t s0 = L->step[i], n = L->n_steps[i];
    int64_t c = L->contact[i], count = 0;
    int found = 0, any = 0;
    double value = L->fs_value[i];
    const double a = L->alpha[i];
    for (int64_t j = 0; j < fs; j++) {
      const double* row = s + j * nsd;
      const double raw = row[L->c_col + 1];
      if (L->ideal[i]) {
        f[j] = raw;
      } else {
        value = value + a * (raw - value); /* envs.objective.ForceSensor.step */
        f[j] = value;
      }
      found = row[L->c_col] > 0;
      any |= found;
      if (c < 0 && found) c = s0 + j;
      const int64_t col = s0 + j < nmax ? s0 + j : nmax; /* past the end: the spare column */
      L->rec_fn[i * cols + col] = f[j];
      L->rec_contact[i * cols + col] = (uint8_t)found;
      L->rec_x[2 * (i * cols + col)] = row[L->p_col];
      L->rec_x[2 * (i * cols + col) + 1] = row[L->p_col + 1];
      if (L->has_limit && f[j] > L->force_limit) count++;
    }
    if (!L->ideal[i]) L->fs_value[i] = value;
    L->contact[i] = c;
    L->fn_last[i] = f[fs - 1];
    L->found_last[i] = (uint8_t)found;
    L->fn_sensor_last[i] = L->law[i * L->law_s + L->s_fmeas];
    const int64_t step = s0 + fs;
    L->step[i] = step;
    B[B_CONTACT * k + r] = (uint8_t)any;

    /* Eq. 12's integrand over the window, summed left to right (zeros outside it). */
    const int64_t start = L->episode_window ? 0 : c;
    const double* ref = L->ref + L->ref_row[i] * nmax * 5;
    double sp = 0.0, sf = 0.0;
    int some = 0;
    for (int64_t j = 0; j < fs; j++) {
      const int64_t idx = s0 + j;
      const int window = idx < n && start >= 0 && idx >= start;
      double tp = 0.0, tf = 0.0;
      if (window) {
        const double* rr = ref + (idx < n - 1 ? idx : n - 1) * 5;
        const double* row = s + j * nsd;
        double e0 = rr[0] - row[L->p_col], e1 = rr[1] - row[L->p_col + 1];
        e0 *= e0;
        e1 *= e1;
        tp = e0 + e1;
        const double d = f[j] - rr[4];
        tf = d * d;
      }
      sp = j == 0 ? tp : sp + tp;
      sf = j == 0 ? tf : sf + tf;
      some |= window;
    }
    const double ndt = -L->dt;
    const double r_pos = some ? ndt * L->weight[i] * sp : 0.0;
    const double r_force = some ? ndt * sf : 0.0;
    const double r_limit = L->has_limit ? L->limit_scale * (double)count : 0.0;
    F[F_POS * k + r] = r_pos;
    F[F_FORCE * k + r] = r_force;
    F[F_LIMIT * k + r] = r_limit;
    F[F_DIV * k + r] = 0.0;
    F[F_REWARD * k + r] = r_pos + r_force + r_limit + 0.0; /* the terms' sum, numpy's order */
    B[B_OVER * k + r] = (uint8_t)(count > 0);
    B[B_DIVERGED * k + r] = 0;
    const int terminated = count > 0 && L->terminate_on_limit;
    B[B_TERMINATED * k + r] = (uint8_t)terminated;

    /* Health: the cheap test every env step, the full one (envs.health.healthy) with it. */
    const double expected = (double)step * L->dt, t = L->time[i * L->time_s];
    const double* qv = L->qvel + i * L->qvel_s;
    const double* qp = L->qpos + i * L->qpos_s;
    int fast = 1, finite = 1;
    for (int64_t d = 0; d < L->nv; d++) {
      fast &= fabs(qv[d]) <= L->max_speed; /* false for NaN */
      finite &= isfinite(qv[d]) != 0;
    }
    for (int64_t d = 0; d < L->nq; d++) finite &= isfinite(qp[d]) != 0;
    const int check = fabs(t - expected) > 0.5 * L->dt || !fast ||
                      step / L->check_every != s0 / L->check_every;
    const int healthy = fabs(t - expected) <= 1e-9 + 1e-9 * expected && finite && fast;
    const int32_t* w = L->warning + i * 2 * L->nwarn;
    int warned = 0;
    for (int64_t m = 0; m < L->nwarn; m++) warned |= ((L->warn_mask >> m) & 1) && w[2 * m + 1] > 0;
    const int diverging = check && (!healthy || warned);
    const int grid_end = s0 < n && n <= step;
    G[G_DIVERGING * k + r] = (uint8_t)diverging;
    G[G_GRID_END * k + r] = (uint8_t)grid_end;
    const int fresh = L->law[i * L->law_s + L->s_kin] == (double)step;
    if (finite && fresh) tip_kinematics(L, i);
    G[G_STALE * k + r] = (uint8_t)(finite && !fresh);
    L->pos_pending[i] = (uint8_t)(finite && fresh);
    n_diverging += diverging;
    n_stale += finite && !fresh;
    n_end += terminated || grid_end;
    env_info(L, i, r, k, F, B);
  }
  counts[0] = n_diverging;
  counts[1] = n_stale;
  counts[2] = n_end;
}

/* The actions a (k, act_dim) of envs ids[r], finite (the caller checks), clipped to [-1, 1]
 * and mapped into the law's rows: numpy's order of operations, so the same bits as
 * EnvCore's numpy path (np.minimum(np.maximum(a, -1), 1), then lo + (a + 1) * 0.5 * span). */
void impedance2r_env_act(const env_layout* L, int64_t k, const int64_t* ids, const double* a) {
  const int64_t d = L->act_dim;
  for (int64_t r = 0; r < k; r++) {
    double* row = L->law + ids[r] * L->law_s + L->act_col;
    for (int64_t j = 0; j < d; j++) {
      double x = a[r * d + j];
      x = x > -1.0 ? x : -1.0;
      x = x < 1.0 ? x : 1.0;
      row[j] = L->act_mode == 0 ? L->act_lo[j] + (x + 1.0) * 0.5 * L->act_span[j]
                                : x * L->act_scale;
    }
  }
}

/* Before a rollout: the MuJoCo warning counters (nwarn) and the clock of envs ids[r], r < k,
 * into before (k, nwarn) and t0 (k). */
void impedance2r_env_warn_save(const env_layout* L, int64_t k, const int64_t* ids, int32_t* before,
                               double* t0) {
  for (int64_t r = 0; r < k; r++) {
    const int32_t* w = L->warning + ids[r] * 2 * L->nwarn;
    for (int64_t m = 0; m < L->nwarn; m++) before[r * L->nwarn + m] = w[2 * m + 1];
    t0[r] = L->time[ids[r] * L->time_s];
  }
}

/* After it: how many of those envs' counters differ from before (MuJoCo warned; a reset may
 * also lower a counter). */
int64_t impedance2r_env_warn_changed(const env_layout* L, int64_t k, const int64_t* ids,
                                     const int32_t* before) {
  int64_t changed = 0;
  for (int64_t r = 0; r < k; r++) {
    const int32_t* w = L->warning + ids[r] * 2 * L->nwarn;
    int differ = 0;
    for (int64_t m = 0; m < L->nwarn; m++) differ |= before[r * L->nwarn + m] != w[2 * m + 1];
    changed += differ;
  }
  return changed;
}

/* MuJoCo's log output (console and MUJOCO_LOG.TXT) off while at least one caller is inside
 * (envs.health.quiet_mujoco): a reference count and the user's configuration under one lock,
 * so nested and concurrent blocks restore it once, when the last one exits. */
static pthread_mutex_t quiet_lock = PTHREAD_MUTEX_INITIALIZER;
static int64_t quiet_depth = 0;
static mjLogConfig quiet_saved;

void impedance2r_quiet_enter(void) {
  pthread_mutex_lock(&quiet_lock);
  if (quiet_depth++ == 0) {
    quiet_saved = mju_getLogConfig();
    mjLogConfig silent = quiet_saved;
    silent.logto_console = 0;
    silent.logto_file = 0;
    mju_setLogConfig(silent);
  }
  pthread_mutex_unlock(&quiet_lock);
}

void impedance2r_quiet_exit(void) {
  pthread_mutex_lock(&quiet_lock);
  if (quiet_depth > 0 && --quiet_depth == 0) mju_setLogConfig(quiet_saved);
  pthread_mutex_unlock(&quiet_lock);
}

static double finite_or_zero(double x) { return isfinite(x) ? x : 0.0; }

/* Every env's observation, obs (N, 20): OBSERVATION_NAMES, a non-finite entry as 0. */
void impedance2r_env_observe(const env_layout* L, double* obs) {
  const int64_t cols = L->nmax + 1;
  for (int64_t i = 0; i < L->nenv; i++) {
    double* o = obs + 20 * i;
    const double* qp = L->qpos + i * L->qpos_s;
    const double* qv = L->qvel + i * L->qvel_s;
    const double* jac = L->jac + 4 * i;
    const int64_t step = L->step[i], n = L->n_steps[i];
    const double* target = L->obs_ref + (L->ref_row[i] * cols + (step < n ? step : n)) * 5;
    const double* law = L->law + i * L->law_s;
    o[0] = qp[0];
    o[1] = qp[1];
    o[2] = qv[0];
    o[3] = qv[1];
    o[4] = L->tip[2 * i];
    o[5] = L->tip[2 * i + 1];
    o[6] = jac[0] * qv[0] + jac[1] * qv[1];
    o[7] = jac[2] * qv[0] + jac[3] * qv[1];
    for (int m = 0; m < 4; m++) o[8 + m] = target[m];
    o[12] = L->fn_last[i];
    o[13] = target[4];
    o[14] = L->time[i * L->time_s];
    o[15] = (double)((step >= L->phase_steps[i]) + (step >= L->phase_steps[L->nenv + i]));
    o[16] = (double)L->found_last[i];
    o[17] = law[L->s_int0];
    o[18] = law[L->s_int0 + 1];
    o[19] = L->fn_sensor_last[i];
    for (int m = 0; m < 20; m++) o[m] = finite_or_zero(o[m]);
  }
}
