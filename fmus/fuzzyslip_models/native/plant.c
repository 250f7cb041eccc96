/*
 * NativePlant: the full slip model of plant.md (sections 1-5) in C, the native twin of
 * RobotPlant. It mirrors fuzzyslip_models/plant.py (contact model, exact load-transfer
 * solve) and integrate.py (error-controlled ROS2 W-method with a forward-difference
 * Jacobian over the five velocity states, reused for `jacobian_interval` accepted
 * substeps) in the same operation order, so that both compute the same bits
 * (docs/model.md). The FMI layer is the shared skeleton (component.c).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "component.h"

#define I(name) (c->v.integer[VR_##name])

static const int STIFF[NS] = {3, 4, 5, 6, 7};
static const double WX_SIGN[4] = {1, 1, -1, -1};
static const double WY_SIGN[4] = {1, -1, 1, -1};

/* ----------------------------------------------------------------- parameters */
static void configure(Instance *c) {
    Model *m = &c->v.state.model;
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
}

int model_configure(Instance *c) {
    const int positive[] = {VR_wheelbase, VR_track_width, VR_wheel_radius, VR_mass_platform, VR_yaw_inertia,
                            VR_peak_adhesion, VR_peak_slip, VR_slip_velocity_floor, VR_gravity};
    const int nonneg[] = {VR_mass_wheel, VR_mass_belt, VR_cog_height, VR_spin_inertia, VR_lateral_friction_ratio,
                          VR_rolling_resistance, VR_bearing_torque};
    for (size_t i = 0; i < sizeof positive / sizeof *positive; i++)
        if (!(c->v.real[positive[i]] > 0)) return invalid_real(c, positive[i], "must be > 0");
    for (size_t i = 0; i < sizeof nonneg / sizeof *nonneg; i++)
        if (!(c->v.real[nonneg[i]] >= 0)) return invalid_real(c, nonneg[i], "must be >= 0");
    double side_inertia = R(spin_inertia) > 0 ? R(spin_inertia)
                                              : (R(mass_wheel) + R(mass_belt)) * R(wheel_radius) * R(wheel_radius);
    if (!(side_inertia > 0))
        return invalid_real(c, VR_spin_inertia, "the side spin inertia must be > 0 (set it, or give the wheels and "
                                                "belts mass)");
    if (I(substeps) < 1) {
        log_error(c, "parameter 'substeps' = %d is invalid: must be >= 1", I(substeps));
        return 0;
    }
    if (I(jacobian_interval) < 1) {
        log_error(c, "parameter 'jacobian_interval' = %d is invalid: must be >= 1", I(jacobian_interval));
        return 0;
    }
    if (!(R(rtol) >= 0)) return invalid_real(c, VR_rtol, "must be >= 0");
    if (!(R(atol) > 0)) return invalid_real(c, VR_atol, "must be > 0");
    if (I(max_substeps) < I(substeps)) {
        log_error(c, "parameter 'max_substeps' = %d is invalid: must be >= substeps (%d)", I(max_substeps),
                  I(substeps));
        return 0;
    }
    if (strcmp(S(measurement), "odometry") != 0 && strcmp(S(measurement), "body") != 0)
        return invalid_string(c, VR_measurement, "must be one of odometry, body");
    configure(c);
    return 1;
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
static void solve(const Instance *c, const double rhs[NX], double k[NX]) {
    double ks[NS];
    for (int a = 0; a < NS; a++) {
        ks[a] = 0;
        for (int b = 0; b < NS; b++) ks[a] += c->v.state.w_inv[a][b] * rhs[STIFF[b]];
    }
    for (int i = 0; i < NX; i++) {
        double coupled = 0; /* summed first, then added: as Ros2._solve */
        for (int j = 0; j < NS; j++) coupled += c->v.state.coupling[i][j] * ks[j];
        k[i] = rhs[i] + coupled;
    }
    for (int a = 0; a < NS; a++) k[STIFF[a]] = ks[a];
}

/* Jacobian when due (or forced), W^-1 for this substep size; 0 if W is singular */
static int prepare(Instance *c, const double f0[NX], double tl, double tr, double h, int fresh) {
    const Model *m = &c->v.state.model;
    if (fresh || !c->v.state.jac_valid || c->v.state.jac_age % I(jacobian_interval) == 0) {
        const double eps = 1.4901161193847656e-08; /* sqrt(machine epsilon) */
        for (int j = 0; j < NS; j++) {
            double shifted[NX], fs[NX];
            memcpy(shifted, c->v.state.X, sizeof shifted);
            double delta = eps * fmax(1.0, fabs(c->v.state.X[STIFF[j]]));
            shifted[STIFF[j]] += delta;
            derivatives(m, shifted, tl, tr, fs);
            for (int i = 0; i < NX; i++) c->v.state.jac[i][j] = (fs[i] - f0[i]) / delta;
        }
        c->v.state.jac_valid = 1;
        c->v.state.jac_age = 0;
        c->v.state.w_h = 0;
    }
    if (h != c->v.state.w_h) {
        double W[NS][NS], gh = GAMMA * h;
        for (int a = 0; a < NS; a++)
            for (int b = 0; b < NS; b++) W[a][b] = (a == b) - gh * c->v.state.jac[STIFF[a]][b];
        if (!invert5(W, c->v.state.w_inv)) return 0;
        for (int i = 0; i < NX; i++) for (int j = 0; j < NS; j++) c->v.state.coupling[i][j] = gh * c->v.state.jac[i][j];
        c->v.state.w_h = h;
    }
    return 1;
}

/* One ROS2 substep from c->v.state.X into y_new; returns the scaled RMS error estimate (INFINITY if
   the substep is not finite). */
static double trial(Instance *c, double tl, double tr, double h, int fresh, double y_new[NX]) {
    const Model *m = &c->v.state.model;
    const double *X = c->v.state.X;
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
        for (int b = 0; b < NS; b++) filtered[a] += c->v.state.w_inv[a][b] * estimate[STIFF[b]];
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
static int advance(Instance *c, double tl, double tr, double t, double h) {
    const int max_sub = I(max_substeps), min_sub = I(substeps);
    const double floor_h = h / max_sub;
    double remaining = h, y_new[NX];
    int taken = 0, fresh = 0;
    while (remaining > 0.0) {
        double proposal = fmin(c->v.state.proposal, h / min_sub);
        int count = (int)ceil(remaining / proposal - PLAN_SLACK);
        if (count < 1) count = 1;
        double sub = remaining / count, planned = remaining;
        for (int j = 0; j < count; j++) {
            double size = j == count - 1 ? planned - sub * (count - 1) : sub;
            double error = trial(c, tl, tr, size, fresh, y_new);
            if (error <= 1.0) {
                memcpy(c->v.state.X, y_new, sizeof y_new);
                taken++;
                fresh = 0;
                c->v.state.jac_age++;
                double growth = error == 0.0 ? MAX_GROWTH : SAFETY / sqrt(error);
                c->v.state.proposal = size * fmin(MAX_GROWTH, fmax(MAX_SHRINK, growth));
                remaining = j == count - 1 ? 0.0 : planned - sub * (j + 1);
                if (taken > max_sub) goto failure;
                continue;
            }
            if (size <= floor_h * (1.0 + 1e-9)) goto failure;
            double shrink = isinf(error) ? MAX_SHRINK : fmax(MAX_SHRINK, SAFETY / sqrt(error));
            c->v.state.proposal = fmax(floor_h, size * shrink);
            fresh = 1;
            remaining = planned - sub * j;
            break;
        }
    }
    return 1;
failure:
    log_error(c,
           "the plant could not meet its tolerance at t = %.6g s after %d accepted substeps (rtol = %g, atol = %g, substep "
           "floor %.3g s = h / max_substeps); loosen rtol/atol, raise max_substeps or shorten the communication step",
           t, taken, R(rtol), R(atol), floor_h);
    return 0;
}

static void publish(Instance *c) {
    const Model *m = &c->v.state.model;
    double *X = c->v.state.X, sx[4], sy[4], n[4], fx[4], fy[4], ax, ay;
    R(x) = X[0]; R(y) = X[1]; R(phi) = X[2];
    R(v_x) = X[3]; R(v_y) = X[4]; R(omega) = X[5];
    R(omega_wheel_left) = X[6]; R(omega_wheel_right) = X[7];
    R(theta_left) = X[8]; R(theta_right) = X[9];
    R(v_odo) = m->r * (X[6] + X[7]) / 2;
    R(omega_odo) = m->r * (X[7] - X[6]) / m->w;
    int odometry = strcmp(S(measurement), "odometry") == 0;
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
        c->v.real[slip_long[i]] = sx[i]; c->v.real[slip_lat[i]] = sy[i]; c->v.real[normal[i]] = n[i];
        c->v.real[flong[i]] = fx[i]; c->v.real[flat[i]] = fy[i];
    }
}


void model_start(Instance *c, double start_time) {
    (void)start_time;
    ModelState *s = &c->v.state;
    memset(s->X, 0, sizeof s->X);
    s->X[0] = R(x0); s->X[1] = R(y0); s->X[2] = R(phi0);
    s->jac_age = 0; s->jac_valid = 0; s->w_h = 0; s->proposal = INFINITY;
    publish(c);
}

void model_after_exchange(Instance *c) { (void)c; }

int model_step(Instance *c, double t, double h) {
    double tl = R(tau_left) + R(tau_dist_left), tr = R(tau_right) + R(tau_dist_right);
    if (!advance(c, tl, tr, t, h)) return 0;
    publish(c);
    return 1;
}

/* Model Exchange: the host integrates X; inputs and tunable parameters act on the derivatives
 * at once. */
void model_get_states(Instance *c, double x[]) { memcpy(x, c->v.state.X, sizeof c->v.state.X); }

void model_set_states(Instance *c, const double x[]) {
    memcpy(c->v.state.X, x, sizeof c->v.state.X);
    publish(c);
}

void model_get_derivatives(Instance *c, double dx[]) {
    double tl = R(tau_left) + R(tau_dist_left), tr = R(tau_right) + R(tau_dist_right);
    derivatives(&c->v.state.model, c->v.state.X, tl, tr, dx);
}
