/*
 * NativeReferenceTrajectory: fuzzyslip_models/trajectory.py and the ReferenceTrajectory
 * component in C: a speed profile with cosine blends and yaw segments with cosine ramps,
 * heading in closed form, the position by 16-point Gauss-Legendre quadrature between knots
 * 0.05 s apart (nodes and weights generated from numpy into variables.h). The sampled
 * `csv` shape is not in the native twin: it is refused with a clear error.
 */
#include <math.h>
#include <string.h>

#include <stdio.h>

#include "component.h"

#define KNOT_SPACING 0.05

static double clip01(double s) { return fmin(fmax(s, 0.0), 1.0); }
static double blend(double s) { return (1.0 - cos(M_PI * clip01(s))) / 2.0; }
static double blend_integral(double s) { s = clip01(s); return (s - sin(M_PI * s) / M_PI) / 2.0; }

static double speed(const ModelState *m, double t) {
    double up = m->t_accel > 0 ? blend(t / m->t_accel) : 1.0;
    double down = m->t_brake > 0 ? blend((t - m->t_brake_start) / m->t_brake) : (double)(t >= m->t_brake_start);
    return m->speed * (up - down) + 0.0;
}

static double yaw_rate(const ModelState *m, double t) {
    double sum = 0.0;
    for (int i = 0; i < m->segments; i++) {
        double up = blend((t - m->seg_start[i]) / m->seg_ramp[i]);
        double down = blend((t - (m->seg_end[i] - m->seg_ramp[i])) / m->seg_ramp[i]);
        sum += m->seg_rate[i] * (up - down);
    }
    return sum;
}

static double heading(const ModelState *m, double phi0, double t) {
    double sum = 0.0;
    for (int i = 0; i < m->segments; i++) {
        double ramp = m->seg_ramp[i];
        double up = ramp * blend_integral((t - m->seg_start[i]) / ramp) + fmax(t - m->seg_start[i] - ramp, 0.0);
        double down = ramp * blend_integral((t - (m->seg_end[i] - ramp)) / ramp) + fmax(t - m->seg_end[i], 0.0);
        sum += m->seg_rate[i] * (up - down);
    }
    return phi0 + sum;
}

static void increment(const Instance *c, double a, double b, double *dx, double *dy) {
    const ModelState *m = &c->v.state;
    double sx = 0.0, sy = 0.0;
    for (int i = 0; i < GL_POINTS; i++) {
        double tau = 0.5 * (b - a) * GL_NODES[i] + 0.5 * (a + b);
        double w = 0.5 * (b - a) * GL_WEIGHTS[i];
        double v = speed(m, tau), phi = heading(m, R(phi0), tau);
        sx += w * (v * cos(phi));
        sy += w * (v * sin(phi));
    }
    *dx = sx;
    *dy = sy;
}

static void restart_knots(ModelState *m, double x0, double y0) {
    m->knots = 1;
    m->knot_x[0] = x0;
    m->knot_y[0] = y0;
}

static void position(Instance *c, double t, double *x, double *y) {
    ModelState *m = &c->v.state;
    if (t <= 0.0) { *x = R(x0); *y = R(y0); return; }
    long k = (long)(t / KNOT_SPACING);
    if (k < m->knots - KNOT_WINDOW) restart_knots(m, R(x0), R(y0));
    while (m->knots <= k) {
        long n = m->knots;
        double dx, dy;
        increment(c, (n - 1) * KNOT_SPACING, n * KNOT_SPACING, &dx, &dy);
        m->knot_x[n % KNOT_WINDOW] = m->knot_x[(n - 1) % KNOT_WINDOW] + dx;
        m->knot_y[n % KNOT_WINDOW] = m->knot_y[(n - 1) % KNOT_WINDOW] + dy;
        m->knots++;
    }
    double xa = m->knot_x[k % KNOT_WINDOW], ya = m->knot_y[k % KNOT_WINDOW], dx, dy;
    double a = k * KNOT_SPACING;
    if (t == a) { *x = xa; *y = ya; return; }
    increment(c, a, t, &dx, &dy);
    *x = xa + dx;
    *y = ya + dy;
}

int model_configure(Instance *c) {
    const char *shape = S(shape);
    if (strcmp(shape, "csv") == 0)
        return invalid_string(c, VR_shape, "the native twin has no 'csv' shape (use the ReferenceTrajectory FMU)");
    if (strcmp(shape, "paper") && strcmp(shape, "straight") && strcmp(shape, "circle") && strcmp(shape, "figure_eight"))
        return invalid_string(c, VR_shape, "must be one of paper, straight, circle, figure_eight, csv");
    if (!(R(speed) >= 0.0)) return invalid_real(c, VR_speed, "must be >= 0");
    if (!(R(yaw_rate) >= 0.0)) return invalid_real(c, VR_yaw_rate, "must be >= 0");
    if (!(R(accel_time) > 0.0)) return invalid_real(c, VR_accel_time, "must be > 0");
    if (!(R(brake_time) > 0.0)) return invalid_real(c, VR_brake_time, "must be > 0");
    if (!(R(ramp_time) > 0.0)) return invalid_real(c, VR_ramp_time, "must be > 0");
    if (!(R(brake_start) >= R(accel_time)))
        return invalid_real(c, VR_brake_start, "must not be before the end of the acceleration (accel_time)");
    if (strcmp(shape, "paper") == 0 && !(R(turn_end) - R(turn_start) >= 2.0 * R(ramp_time)))
        return invalid_real(c, VR_turn_end,
                            "the arc must last at least two ramp times (turn_end - turn_start >= 2 ramp_time)");
    if ((strcmp(shape, "circle") == 0 || strcmp(shape, "figure_eight") == 0) && !(R(yaw_rate) > 0.0)) {
        char rule[64];
        snprintf(rule, sizeof rule, "must be > 0 for shape '%s'", shape);
        return invalid_real(c, VR_yaw_rate, rule);
    }
    if (!(R(wheel_radius) > 0.0)) return invalid_real(c, VR_wheel_radius, "must be > 0");
    if (!(R(track_width) > 0.0)) return invalid_real(c, VR_track_width, "must be > 0");
    ModelState *m = &c->v.state;
    m->speed = R(speed); m->t_accel = R(accel_time); m->t_brake_start = R(brake_start); m->t_brake = R(brake_time);
    double sign = B(clockwise) ? -1.0 : 1.0;
    m->segments = 0;
    if (strcmp(shape, "paper") == 0) {
        m->segments = 1;
        m->seg_start[0] = R(turn_start); m->seg_end[0] = R(turn_end); m->seg_rate[0] = sign * R(yaw_rate);
    } else if (strcmp(shape, "circle") == 0) {
        m->segments = 1;
        m->seg_start[0] = R(accel_time); m->seg_end[0] = R(brake_start); m->seg_rate[0] = sign * R(yaw_rate);
    } else if (strcmp(shape, "figure_eight") == 0) { /* two full turns of opposite sense */
        double lap = 2.0 * M_PI / R(yaw_rate) + R(ramp_time), first = R(accel_time);
        m->segments = 2;
        m->seg_start[0] = first; m->seg_end[0] = first + lap; m->seg_rate[0] = R(yaw_rate);
        m->seg_start[1] = first + lap; m->seg_end[1] = first + 2.0 * lap; m->seg_rate[1] = -R(yaw_rate);
    }
    for (int i = 0; i < m->segments; i++) m->seg_ramp[i] = R(ramp_time);
    restart_knots(m, R(x0), R(y0));
    return 1;
}

static void publish(Instance *c, double t) {
    const ModelState *m = &c->v.state;
    double x, y;
    position(c, t, &x, &y);
    R(x_d) = x; R(y_d) = y;
    R(phi_d) = heading(m, R(phi0), t);
    R(v_d) = speed(m, t);
    R(omega_d) = yaw_rate(m, t);
    double half = R(omega_d) * R(track_width) / 2.0;
    R(omega_wheel_left_d) = (R(v_d) - half) / R(wheel_radius);
    R(omega_wheel_right_d) = (R(v_d) + half) / R(wheel_radius);
}

void model_start(Instance *c, double start_time) { publish(c, start_time); }
void model_after_exchange(Instance *c) { (void)c; }

int model_step(Instance *c, double t, double h) {
    publish(c, t + h);
    return 1;
}
