/*
 * NativePlant: the full slip model of plant.md (sections 1-5) as an FMI 2.0 co-simulation
 * FMU in plain C, needing no Python at run time. It mirrors fuzzyslip_models/plant.py
 * (contact model, exact load-transfer solve) and integrate.py (error-controlled ROS2
 * W-method with a forward-difference Jacobian over the five velocity states, reused for
 * `jacobian_interval` accepted substeps). Variable names, value references, units and start values
 * come from the Python component through the generated header `variables.h`, so the two
 * plants expose the same interface.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "variables.h" /* NVARS, VR_<name>, START_REAL[], START_INT[], IS_TUNABLE[] ... */

#define NX 10
#define NS 5
static const int STIFF[NS] = {3, 4, 5, 6, 7};
static const double WX_SIGN[4] = {1, 1, -1, -1};
static const double WY_SIGN[4] = {1, -1, 1, -1};

typedef struct {
    double m, r, w, wx[4], wy[4], n0[4], cx[4], cy[4], omega_eps, i_s, two_mu_lam, lam2, floor_v, ky,
        fr, mb, iz, g, h;
} Model;

typedef struct {
    double real[NVARS];
    int integer[NVARS];
    char measurement[32];
    double X[NX];
    /* integrator state: cached Jacobian, W^-1 and coupling for the substep w_h, the proposed substep */
    double jac[NX][NS], w_inv[NS][NS], coupling[NX][NS], w_h, proposal;
    int jac_age, jac_valid;
    Model model;
    int model_valid;
    double start_time;
    fmi2CallbackFunctions cb;
    char name[128];
} Plant;

#define R(name) (c->real[VR_##name])
#define I(name) (c->integer[VR_##name])

static void logmsg(Plant *c, fmi2Status status, const char *fmt, ...) {
    char buf[512];
    va_list args;
    va_start(args, fmt);
    vsnprintf(buf, sizeof buf, fmt, args);
    va_end(args);
    if (c->cb.logger) c->cb.logger(c->cb.componentEnvironment, c->name, status, "logStatusError", "%s", buf);
}

/* ----------------------------------------------------------------- parameters */
static int validate(Plant *c) {
    const char *positive[] = {"wheelbase", "track_width", "wheel_radius", "mass_platform", "yaw_inertia",
                              "peak_adhesion", "peak_slip", "slip_velocity_floor", "gravity"};
    const int positive_vr[] = {VR_wheelbase, VR_track_width, VR_wheel_radius, VR_mass_platform, VR_yaw_inertia,
                               VR_peak_adhesion, VR_peak_slip, VR_slip_velocity_floor, VR_gravity};
    const char *nonneg[] = {"mass_wheel", "mass_belt", "cog_height", "spin_inertia", "lateral_friction_ratio",
                            "rolling_resistance", "bearing_torque"};
    const int nonneg_vr[] = {VR_mass_wheel, VR_mass_belt, VR_cog_height, VR_spin_inertia,
                             VR_lateral_friction_ratio, VR_rolling_resistance, VR_bearing_torque};
    for (int i = 0; i < NVARS; i++)
        if (IS_REAL[i] && !isfinite(c->real[i])) {
            logmsg(c, fmi2Error, "parameter '%s' = %g is invalid: must be a finite number", NAMES[i], c->real[i]);
            return 0;
        }
    for (size_t i = 0; i < sizeof positive_vr / sizeof *positive_vr; i++)
        if (!(c->real[positive_vr[i]] > 0)) {
            logmsg(c, fmi2Error, "parameter '%s' = %g is invalid: must be > 0", positive[i], c->real[positive_vr[i]]);
            return 0;
        }
    for (size_t i = 0; i < sizeof nonneg_vr / sizeof *nonneg_vr; i++)
        if (!(c->real[nonneg_vr[i]] >= 0)) {
            logmsg(c, fmi2Error, "parameter '%s' = %g is invalid: must be >= 0", nonneg[i], c->real[nonneg_vr[i]]);
            return 0;
        }
    if (I(substeps) < 1) { logmsg(c, fmi2Error, "parameter 'substeps' = %d is invalid: must be >= 1", I(substeps)); return 0; }
    if (I(jacobian_interval) < 1) {
        logmsg(c, fmi2Error, "parameter 'jacobian_interval' = %d is invalid: must be >= 1", I(jacobian_interval));
        return 0;
    }
    if (!(R(rtol) >= 0)) { logmsg(c, fmi2Error, "parameter 'rtol' = %g is invalid: must be >= 0", R(rtol)); return 0; }
    if (!(R(atol) > 0)) { logmsg(c, fmi2Error, "parameter 'atol' = %g is invalid: must be > 0", R(atol)); return 0; }
    if (I(max_substeps) < I(substeps)) {
        logmsg(c, fmi2Error, "parameter 'max_substeps' = %d is invalid: must be >= substeps (%d)", I(max_substeps),
               I(substeps));
        return 0;
    }
    if (strcmp(c->measurement, "odometry") != 0 && strcmp(c->measurement, "body") != 0) {
        logmsg(c, fmi2Error, "parameter 'measurement' = '%s' is invalid: must be one of odometry, body", c->measurement);
        return 0;
    }
    return 1;
}

static void configure(Plant *c) {
    Model *m = &c->model;
    m->m = R(mass_platform) + 4 * R(mass_wheel) + 2 * R(mass_belt);
    m->r = R(wheel_radius);
    m->w = R(track_width);
    m->h = R(cog_height);
    m->g = R(gravity);
    for (int i = 0; i < 4; i++) {
        m->wx[i] = WX_SIGN[i] * R(wheelbase) / 2;
        m->wy[i] = WY_SIGN[i] * R(track_width) / 2;
        m->n0[i] = m->m * m->g / 4;
        m->cx[i] = -WX_SIGN[i] * m->m * m->h / (2 * R(wheelbase));
        m->cy[i] = -WY_SIGN[i] * m->m * m->h / (2 * R(track_width));
    }
    m->omega_eps = R(slip_velocity_floor) / m->r;
    m->i_s = R(spin_inertia) > 0 ? R(spin_inertia) : (R(mass_wheel) + R(mass_belt)) * m->r * m->r;
    m->two_mu_lam = 2 * R(peak_adhesion) * R(peak_slip);
    m->lam2 = R(peak_slip) * R(peak_slip);
    m->floor_v = R(slip_velocity_floor);
    m->ky = R(lateral_friction_ratio);
    m->fr = R(rolling_resistance);
    m->mb = R(bearing_torque);
    m->iz = R(yaw_inertia);
    c->model_valid = 1;
}

/* ------------------------------------------------------------------- the model */
/* Minimum-norm loads of the wheels in contact (vertical row weighted), as plant.py does. */
static void distribution(const Model *m, const int active[4], double n0[4], double cx[4], double cy[4]) {
    const double wv = 1e8;
    double A[3][4], AAt[3][3] = {{0}}, inv[3][3];
    for (int j = 0; j < 4; j++) {
        A[0][j] = active[j] ? wv : 0;
        A[1][j] = active[j] ? m->wx[j] : 0;
        A[2][j] = active[j] ? m->wy[j] : 0;
    }
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            for (int j = 0; j < 4; j++) AAt[a][b] += A[a][j] * A[b][j];
    for (int a = 0; a < 3; a++) AAt[a][a] += 1e-12 * (AAt[0][0] + AAt[1][1] + AAt[2][2]) + 1e-300;
    /* 3x3 inverse by cofactors */
    double det = AAt[0][0] * (AAt[1][1] * AAt[2][2] - AAt[1][2] * AAt[2][1])
               - AAt[0][1] * (AAt[1][0] * AAt[2][2] - AAt[1][2] * AAt[2][0])
               + AAt[0][2] * (AAt[1][0] * AAt[2][1] - AAt[1][1] * AAt[2][0]);
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) {
            int a1 = (b + 1) % 3, a2 = (b + 2) % 3, b1 = (a + 1) % 3, b2 = (a + 2) % 3;
            inv[a][b] = (AAt[a1][b1] * AAt[a2][b2] - AAt[a1][b2] * AAt[a2][b1]) / det;
        }
    double rhs[3][3] = {{wv * m->m * m->g, 0, 0}, {0, -m->m * m->h, 0}, {0, 0, -m->m * m->h}};
    for (int j = 0; j < 4; j++) {
        double out[3] = {0, 0, 0};
        for (int k = 0; k < 3; k++)
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++) out[k] += A[a][j] * inv[a][b] * rhs[k][b];
        n0[j] = out[0]; cx[j] = out[1]; cy[j] = out[2];
    }
}

static void contact(const Model *m, double vx, double vy, double om, double sl, double sr, double sx[4],
                    double sy[4], double n[4], double fx[4], double fy[4], double *ax, double *ay) {
    double gx[4], gy[4];
    double rims[4] = {m->r * sl, m->r * sr, m->r * sl, m->r * sr};
    for (int i = 0; i < 4; i++) {
        double vxi = vx - om * m->wy[i], vyi = vy + om * m->wx[i];
        double ref = fmax(fmax(fabs(rims[i]), sqrt(vxi * vxi + vyi * vyi)), m->floor_v);
        sx[i] = (rims[i] - vxi) / ref;
        sy[i] = -vyi / ref;
        double k = m->two_mu_lam / (m->lam2 + sx[i] * sx[i] + sy[i] * sy[i]);
        gx[i] = k * sx[i];
        gy[i] = m->ky * k * sy[i];
    }
    int active[4] = {1, 1, 1, 1};
    double n0[4], cx[4], cy[4];
    memcpy(n0, m->n0, sizeof n0); memcpy(cx, m->cx, sizeof cx); memcpy(cy, m->cy, sizeof cy);
    for (;;) {
        /* sums first, then subtracted: the operation order of plant.py, so both round alike */
        double s11 = 0, s12 = 0, s21 = 0, s22 = 0, b1 = 0, b2 = 0;
        for (int i = 0; i < 4; i++) {
            s11 += cx[i] * gx[i]; s12 += cy[i] * gx[i];
            s21 += cx[i] * gy[i]; s22 += cy[i] * gy[i];
            b1 += n0[i] * gx[i]; b2 += n0[i] * gy[i];
        }
        double a11 = m->m - s11, a12 = -s12, a21 = -s21, a22 = m->m - s22;
        double det = a11 * a22 - a12 * a21;
        *ax = (b1 * a22 - a12 * b2) / det;
        *ay = (a11 * b2 - a21 * b1) / det;
        int lifted = 0, any = 0;
        for (int i = 0; i < 4; i++) {
            n[i] = active[i] ? n0[i] + cx[i] * *ax + cy[i] * *ay : 0.0;
            if (active[i] && n[i] < 0) { active[i] = 0; lifted = 1; }
            any |= active[i];
        }
        if (!lifted) break;
        if (!any) { for (int i = 0; i < 4; i++) n[i] = 0; break; }
        distribution(m, active, n0, cx, cy);
    }
    for (int i = 0; i < 4; i++) { fx[i] = n[i] * gx[i]; fy[i] = n[i] * gy[i]; }
}

static void derivatives(const Model *m, const double X[NX], double tl, double tr, double dX[NX]) {
    double sx[4], sy[4], n[4], fx[4], fy[4], ax, ay;
    double phi = X[2], vx = X[3], vy = X[4], om = X[5], sl = X[6], sr = X[7];
    contact(m, vx, vy, om, sl, sr, sx, sy, n, fx, fy, &ax, &ay);
    double yaw = 0;
    for (int i = 0; i < 4; i++) yaw += m->wx[i] * fy[i];
    for (int i = 0; i < 4; i++) yaw -= m->wy[i] * fx[i];
    double rr = m->fr * m->r;
    double trr_l = (rr * (n[0] + n[2]) + 2 * m->mb) * tanh(sl / m->omega_eps);
    double trr_r = (rr * (n[1] + n[3]) + 2 * m->mb) * tanh(sr / m->omega_eps);
    double c = cos(phi), s = sin(phi);
    dX[0] = vx * c - vy * s;
    dX[1] = vx * s + vy * c;
    dX[2] = om;
    dX[3] = ax + om * vy;
    dX[4] = ay - om * vx;
    dX[5] = yaw / m->iz;
    dX[6] = (tl - m->r * (fx[0] + fx[2]) - trr_l) / m->i_s;
    dX[7] = (tr - m->r * (fx[1] + fx[3]) - trr_r) / m->i_s;
    dX[8] = sl;
    dX[9] = sr;
}

/* Gauss-Jordan inverse of a 5x5 matrix with partial pivoting; 0 if singular. */
static int invert5(double a[NS][NS], double inv[NS][NS]) {
    double m[NS][2 * NS];
    for (int i = 0; i < NS; i++)
        for (int j = 0; j < NS; j++) { m[i][j] = a[i][j]; m[i][NS + j] = (i == j); }
    for (int col = 0; col < NS; col++) {
        int piv = col;
        for (int i = col + 1; i < NS; i++) if (fabs(m[i][col]) > fabs(m[piv][col])) piv = i;
        if (m[piv][col] == 0) return 0;
        if (piv != col) for (int j = 0; j < 2 * NS; j++) { double t = m[col][j]; m[col][j] = m[piv][j]; m[piv][j] = t; }
        double d = m[col][col];
        for (int j = 0; j < 2 * NS; j++) m[col][j] /= d;
        for (int i = 0; i < NS; i++)
            if (i != col && m[i][col] != 0) {
                double f = m[i][col];
                for (int j = 0; j < 2 * NS; j++) m[i][j] -= f * m[col][j];
            }
    }
    for (int i = 0; i < NS; i++) for (int j = 0; j < NS; j++) inv[i][j] = m[i][NS + j];
    return 1;
}

static const double GAMMA = 1.0 + 0.70710678118654752440; /* 1 + 1/sqrt(2) */
/* step-size controller, as integrate.py */
static const double SAFETY = 0.9, MAX_GROWTH = 5.0, MAX_SHRINK = 0.2, PLAN_SLACK = 1e-9;

/* W = I - gh J with J nonzero only in the stiff columns: k = W^-1 rhs by block back-substitution */
static void solve(const Plant *c, const double rhs[NX], double k[NX]) {
    double ks[NS];
    for (int a = 0; a < NS; a++) {
        ks[a] = 0;
        for (int b = 0; b < NS; b++) ks[a] += c->w_inv[a][b] * rhs[STIFF[b]];
    }
    for (int i = 0; i < NX; i++) {
        double coupled = 0; /* summed first, then added: as Ros2._solve */
        for (int j = 0; j < NS; j++) coupled += c->coupling[i][j] * ks[j];
        k[i] = rhs[i] + coupled;
    }
    for (int a = 0; a < NS; a++) k[STIFF[a]] = ks[a];
}

/* Jacobian when due (or forced), W^-1 for this substep size; 0 if W is singular */
static int prepare(Plant *c, const double f0[NX], double tl, double tr, double h, int fresh) {
    const Model *m = &c->model;
    if (fresh || !c->jac_valid || c->jac_age % I(jacobian_interval) == 0) {
        const double eps = 1.4901161193847656e-08; /* sqrt(machine epsilon) */
        for (int j = 0; j < NS; j++) {
            double shifted[NX], fs[NX];
            memcpy(shifted, c->X, sizeof shifted);
            double delta = eps * fmax(1.0, fabs(c->X[STIFF[j]]));
            shifted[STIFF[j]] += delta;
            derivatives(m, shifted, tl, tr, fs);
            for (int i = 0; i < NX; i++) c->jac[i][j] = (fs[i] - f0[i]) / delta;
        }
        c->jac_valid = 1;
        c->jac_age = 0;
        c->w_h = 0;
    }
    if (h != c->w_h) {
        double W[NS][NS], gh = GAMMA * h;
        for (int a = 0; a < NS; a++)
            for (int b = 0; b < NS; b++) W[a][b] = (a == b) - gh * c->jac[STIFF[a]][b];
        if (!invert5(W, c->w_inv)) return 0;
        for (int i = 0; i < NX; i++) for (int j = 0; j < NS; j++) c->coupling[i][j] = gh * c->jac[i][j];
        c->w_h = h;
    }
    return 1;
}

/* One ROS2 substep from c->X into y_new; returns the scaled RMS error estimate (INFINITY if
   the substep is not finite). */
static double trial(Plant *c, double tl, double tr, double h, int fresh, double y_new[NX]) {
    const Model *m = &c->model;
    const double *X = c->X;
    double f0[NX], k1[NX], k2[NX], y1[NX], rhs[NX], estimate[NX];
    derivatives(m, X, tl, tr, f0);
    if (!prepare(c, f0, tl, tr, h, fresh)) return INFINITY;
    solve(c, f0, k1);
    for (int i = 0; i < NX; i++) y1[i] = X[i] + h * k1[i];
    derivatives(m, y1, tl, tr, rhs);
    for (int i = 0; i < NX; i++) rhs[i] -= 2 * k1[i];
    solve(c, rhs, k2);
    double sum = 0;
    for (int i = 0; i < NX; i++) { y_new[i] = X[i] + h * (1.5 * k1[i] + 0.5 * k2[i]); sum += y_new[i]; }
    if (!isfinite(sum)) return INFINITY;
    for (int i = 0; i < NX; i++) estimate[i] = (k1[i] + k2[i]) * (0.5 * h);
    double filtered[NS]; /* the stiff block through its W^-1, as Ros2._trial */
    for (int a = 0; a < NS; a++) {
        filtered[a] = 0;
        for (int b = 0; b < NS; b++) filtered[a] += c->w_inv[a][b] * estimate[STIFF[b]];
    }
    for (int a = 0; a < NS; a++) estimate[STIFF[a]] = filtered[a];
    double squares = 0;
    for (int i = 0; i < NX; i++) {
        double scale = R(atol) + R(rtol) * fmax(fabs(X[i]), fabs(y_new[i]));
        double e = estimate[i] / scale;
        squares += e * e;
    }
    double error = sqrt(squares / NX);
    return isfinite(error) ? error : INFINITY;
}

/* The communication step [t, t + h] in error-controlled substeps, as Ros2.advance in
   integrate.py; 0 (with the message logged) when the tolerance cannot be met. */
static int advance(Plant *c, double tl, double tr, double t, double h) {
    const int max_sub = I(max_substeps), min_sub = I(substeps);
    const double floor_h = h / max_sub;
    double remaining = h, y_new[NX];
    int taken = 0, fresh = 0;
    while (remaining > 0.0) {
        double proposal = fmin(c->proposal, h / min_sub);
        int count = (int)ceil(remaining / proposal - PLAN_SLACK);
        if (count < 1) count = 1;
        double sub = remaining / count, planned = remaining;
        for (int j = 0; j < count; j++) {
            double size = j == count - 1 ? planned - sub * (count - 1) : sub;
            double error = trial(c, tl, tr, size, fresh, y_new);
            if (error <= 1.0) {
                memcpy(c->X, y_new, sizeof y_new);
                taken++;
                fresh = 0;
                c->jac_age++;
                double growth = error == 0.0 ? MAX_GROWTH : SAFETY / sqrt(error);
                c->proposal = size * fmin(MAX_GROWTH, fmax(MAX_SHRINK, growth));
                remaining = j == count - 1 ? 0.0 : planned - sub * (j + 1);
                if (taken > max_sub) goto failure;
                continue;
            }
            if (size <= floor_h * (1.0 + 1e-9)) goto failure;
            double shrink = isinf(error) ? MAX_SHRINK : fmax(MAX_SHRINK, SAFETY / sqrt(error));
            c->proposal = fmax(floor_h, size * shrink);
            fresh = 1;
            remaining = planned - sub * j;
            break;
        }
    }
    return 1;
failure:
    logmsg(c, fmi2Error,
           "the plant could not meet its tolerance at t = %.6g s with %d substeps (rtol = %g, atol = %g, substep "
           "floor %.3g s = h / max_substeps); loosen rtol/atol, raise max_substeps or shorten the communication step",
           t, taken, R(rtol), R(atol), floor_h);
    return 0;
}

static void publish(Plant *c) {
    const Model *m = &c->model;
    double *X = c->X, sx[4], sy[4], n[4], fx[4], fy[4], ax, ay;
    R(x) = X[0]; R(y) = X[1]; R(phi) = X[2];
    R(v_x) = X[3]; R(v_y) = X[4]; R(omega) = X[5];
    R(omega_wheel_left) = X[6]; R(omega_wheel_right) = X[7];
    R(theta_left) = X[8]; R(theta_right) = X[9];
    R(v_odo) = m->r * (X[6] + X[7]) / 2;
    R(omega_odo) = m->r * (X[7] - X[6]) / m->w;
    int odometry = strcmp(c->measurement, "odometry") == 0;
    R(v_meas) = odometry ? R(v_odo) : X[3];
    R(omega_meas) = odometry ? R(omega_odo) : X[5];
    R(rolling_resistance_active) = R(rolling_resistance);
    contact(m, X[3], X[4], X[5], X[6], X[7], sx, sy, n, fx, fy, &ax, &ay);
    R(a_x) = ax; R(a_y) = ay;
    const int slip_long[4] = {VR_slip_long_1, VR_slip_long_2, VR_slip_long_3, VR_slip_long_4};
    const int slip_lat[4] = {VR_slip_lat_1, VR_slip_lat_2, VR_slip_lat_3, VR_slip_lat_4};
    const int normal[4] = {VR_normal_force_1, VR_normal_force_2, VR_normal_force_3, VR_normal_force_4};
    const int flong[4] = {VR_force_long_1, VR_force_long_2, VR_force_long_3, VR_force_long_4};
    const int flat[4] = {VR_force_lat_1, VR_force_lat_2, VR_force_lat_3, VR_force_lat_4};
    for (int i = 0; i < 4; i++) {
        c->real[slip_long[i]] = sx[i]; c->real[slip_lat[i]] = sy[i]; c->real[normal[i]] = n[i];
        c->real[flong[i]] = fx[i]; c->real[flat[i]] = fy[i];
    }
}

/* --------------------------------------------------------------- FMI 2.0 API */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || strcmp(guid, GUID) != 0) {
        if (cb && cb->logger)
            cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                       "NativePlant: co-simulation only, and the GUID must be %s", GUID);
        return NULL;
    }
    Plant *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->cb = *cb;
    snprintf(c->name, sizeof c->name, "%s", name);
    for (int i = 0; i < NVARS; i++) { c->real[i] = START_REAL[i]; c->integer[i] = START_INT[i]; }
    snprintf(c->measurement, sizeof c->measurement, "%s", START_MEASUREMENT);
    return c;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ((Plant *)comp)->start_time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    Plant *c = comp;
    if (!validate(c)) return fmi2Error;
    configure(c);
    memset(c->X, 0, sizeof c->X);
    c->X[0] = R(x0); c->X[1] = R(y0); c->X[2] = R(phi0);
    c->jac_age = 0; c->jac_valid = 0; c->w_h = 0; c->proposal = INFINITY;
    publish(c);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Plant *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NVARS || !IS_REAL[vr[i]]) { logmsg(c, fmi2Error, "no Real variable with value reference %u", vr[i]); return fmi2Error; }
        v[i] = c->real[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Plant *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NVARS || !IS_REAL[vr[i]] || IS_OUTPUT[vr[i]]) {
            logmsg(c, fmi2Error, "value reference %u is not a settable Real", vr[i]);
            return fmi2Error;
        }
        c->real[vr[i]] = v[i];
        if (IS_PARAMETER[vr[i]]) c->model_valid = 0;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Plant *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NVARS || !IS_INTEGER[vr[i]]) return fmi2Error;
        v[i] = c->integer[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    Plant *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NVARS || !IS_INTEGER[vr[i]]) return fmi2Error;
        c->integer[vr[i]] = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v;
    return n == 0 ? fmi2OK : fmi2Error;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v;
    return n == 0 ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Plant *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_measurement) return fmi2Error;
        v[i] = c->measurement;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    Plant *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_measurement) return fmi2Error;
        snprintf(c->measurement, sizeof c->measurement, "%s", v[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    (void)no_set_prior;
    Plant *c = comp;
    if (!c->model_valid) {
        /* a tunable parameter changed: validated and applied at this communication point */
        if (!validate(c)) return fmi2Error;
        configure(c);
    }
    double tl = R(tau_left) + R(tau_dist_left), tr = R(tau_right) + R(tau_dist_right);
    if (!advance(c, tl, tr, t, h)) return fmi2Error;
    publish(c);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    Plant *copy = malloc(sizeof(Plant));
    if (!copy) return fmi2Error;
    memcpy(copy, comp, sizeof(Plant));
    *state = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    Plant *c = comp;
    fmi2CallbackFunctions cb = c->cb;
    char name[128];
    memcpy(name, c->name, sizeof name);
    memcpy(c, state, sizeof(Plant));
    c->cb = cb;
    memcpy(c->name, name, sizeof name);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    free(*state);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)c; (void)s; (void)size;
    return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)c; (void)s; (void)b; (void)n;
    return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)c; (void)b; (void)n; (void)s;
    return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v;
    return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v;
    return fmi2Error;
}
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
