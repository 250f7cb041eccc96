/*
 * NativeAdaptiveFuzzyController: fuzzyslip_models/fuzzy.py and the AdaptiveFuzzyController
 * component in C (paper eq. 12-35): Gaussian memberships in the log domain, product
 * inference, the control law with its fuzzy, P and robust parts, the paper or consistent
 * torque mapping, and forward-Euler adaptation of Gamma_hat after the torque of the step.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <stdio.h>

#include "component.h"

/* Whitespace or comma separated numbers, as component.parse_numbers; count or -1 (logged). */
static int parse_numbers(Instance *c, int vr, double out[MAX_MEMBERSHIPS]) {
    const char *p = c->v.string[vr];
    int n = 0;
    while (*p) {
        while (*p == ' ' || *p == ',' || *p == '\t' || *p == '\n') p++;
        if (!*p) break;
        char *end;
        double value = strtod(p, &end);
        if (end == p || (*end && *end != ' ' && *end != ',' && *end != '\t' && *end != '\n')) {
            invalid_string(c, vr, "must be a list of numbers such as '0 0.2 0.4'");
            return -1;
        }
        if (n == MAX_MEMBERSHIPS) {
            invalid_string(c, vr, "holds more numbers than the native controller allows (16)");
            return -1;
        }
        if (!isfinite(value)) { invalid_string(c, vr, "numbers must be finite"); return -1; }
        out[n++] = value;
        p = end;
    }
    if (n == 0) { invalid_string(c, vr, "must hold at least one number"); return -1; }
    return n;
}

int model_configure(Instance *c) {
    const int gains[] = {VR_k_p_v, VR_k_p_omega, VR_k_q_v, VR_k_q_omega, VR_gamma_v, VR_gamma_omega};
    for (int i = 0; i < 6; i++)
        if (!(c->v.real[gains[i]] >= 0.0)) return invalid_real(c, gains[i], "must be >= 0");
    if (!(R(wheel_radius) > 0.0)) return invalid_real(c, VR_wheel_radius, "must be > 0");
    if (!(R(track_width) > 0.0)) return invalid_real(c, VR_track_width, "must be > 0");
    const int centres[] = {VR_centres_v, VR_centres_omega, VR_centres_v_dot, VR_centres_omega_dot};
    const int widths[] = {VR_widths_v, VR_widths_omega, VR_widths_v_dot, VR_widths_omega_dot};
    ModelState next = c->v.state;
    next.inputs = B(use_command_derivative) ? 4 : 2;
    next.rules = 1;
    for (int i = 0; i < next.inputs; i++) {
        int nc = parse_numbers(c, centres[i], next.centres[i]);
        if (nc < 0) return 0;
        int nw = parse_numbers(c, widths[i], next.widths[i]);
        if (nw < 0) return 0;
        if (nw != nc) {
            char rule[128];
            snprintf(rule, sizeof rule, "needs one width per centre (%d centres in %s)", nc, NAMES[centres[i]]);
            return invalid_string(c, widths[i], rule);
        }
        for (int k = 0; k < nw; k++)
            if (!(next.widths[i][k] > 0.0)) return invalid_string(c, widths[i], "every width must be > 0");
        next.counts[i] = nc;
        next.rules *= nc;
    }
    if (next.rules > MAX_RULES) return invalid_string(c, centres[0], "makes more rules than the native controller allows");
    if (strcmp(S(torque_mapping), "paper") != 0 && strcmp(S(torque_mapping), "consistent") != 0)
        return invalid_string(c, VR_torque_mapping, "must be one of paper, consistent");
    if (!(R(boundary_layer) > 0.0)) return invalid_real(c, VR_boundary_layer, "must be > 0");
    int consistent = strcmp(S(torque_mapping), "consistent") == 0;
    if (!consistent && !(R(robust_gain) >= 0.0)) return invalid_real(c, VR_robust_gain, "must be >= 0");
    if (consistent && !(R(robust_gain_q_v) >= 0.0)) return invalid_real(c, VR_robust_gain_q_v, "must be >= 0");
    if (consistent && !(R(robust_gain_q_omega) >= 0.0)) return invalid_real(c, VR_robust_gain_q_omega, "must be >= 0");
    if (next.rules != c->v.state.rules) memset(next.gamma_hat, 0, sizeof next.gamma_hat); /* a new law */
    c->v.state = next;
    return 1;
}

/* Normalised fuzzy basis functions in row-major rule order, via the log domain. */
static void basis(const ModelState *m, const double x[MAX_INPUTS], double p[MAX_RULES]) {
    static double exponent[MAX_RULES], grown[MAX_RULES];
    int size = 1;
    exponent[0] = 0.0;
    for (int i = 0; i < m->inputs; i++) {
        for (int a = 0; a < size; a++)
            for (int b = 0; b < m->counts[i]; b++) {
                double z = (x[i] - m->centres[i][b]) / m->widths[i][b];
                grown[a * m->counts[i] + b] = exponent[a] + -(z * z);
            }
        size *= m->counts[i];
        memcpy(exponent, grown, size * sizeof *exponent);
    }
    double top = exponent[0];
    for (int j = 1; j < size; j++) if (exponent[j] > top) top = exponent[j];
    double sum = 0.0;
    for (int j = 0; j < size; j++) { p[j] = exp(exponent[j] - top); sum += p[j]; }
    for (int j = 0; j < size; j++) p[j] /= sum;
}

static void to_torque(const Instance *c, int consistent, double q1, double q2, double *left, double *right) {
    if (!consistent) { *left = q1; *right = q2; return; }
    double r = R(wheel_radius), w = R(track_width);
    *left = r * (q1 / 2.0 - q2 / w);
    *right = r * (q1 / 2.0 + q2 / w);
}

/* The law at this step's inputs; leaves the basis in p and the error in s. */
static void evaluate(Instance *c, double p[MAX_RULES], double s[2]) {
    const ModelState *m = &c->v.state;
    int consistent = strcmp(S(torque_mapping), "consistent") == 0;
    s[0] = R(v_cmd) - R(v_meas);
    s[1] = R(omega_cmd) - R(omega_meas);
    double x[MAX_INPUTS] = {R(v_meas), R(omega_meas), R(v_cmd_dot), R(omega_cmd_dot)};
    basis(m, x, p);
    double fuzzy[2] = {0.0, 0.0};
    if (B(compensation))
        for (int k = 0; k < 2; k++) {
            double sum = 0.0;
            for (int j = 0; j < m->rules; j++) sum += m->gamma_hat[j][k] * p[j];
            fuzzy[k] = sum;
        }
    double gain_v = consistent ? R(k_q_v) : R(k_p_v), gain_omega = consistent ? R(k_q_omega) : R(k_p_omega);
    double prop[2] = {gain_v * s[0], gain_omega * s[1]};
    double robust[2] = {0.0, 0.0};
    if (B(robust)) {
        double scale = 1.0 / fmax(hypot(s[0], s[1]), R(boundary_layer));
        double rho_v = consistent ? R(robust_gain_q_v) : R(robust_gain);
        double rho_omega = consistent ? R(robust_gain_q_omega) : R(robust_gain);
        robust[0] = rho_v * scale * s[0];
        robust[1] = rho_omega * scale * s[1];
    }
    to_torque(c, consistent, fuzzy[0], fuzzy[1], &R(tau_fuzzy_left), &R(tau_fuzzy_right));
    to_torque(c, consistent, prop[0], prop[1], &R(tau_p_left), &R(tau_p_right));
    to_torque(c, consistent, robust[0], robust[1], &R(tau_robust_left), &R(tau_robust_right));
    R(tau_left) = R(tau_fuzzy_left) + R(tau_p_left) + R(tau_robust_left);
    R(tau_right) = R(tau_fuzzy_right) + R(tau_p_right) + R(tau_robust_right);
    R(s_v) = s[0];
    R(s_omega) = s[1];
}

void model_start(Instance *c, double start_time) {
    (void)start_time;
    double p[MAX_RULES], s[2];
    memset(c->v.state.gamma_hat, 0, sizeof c->v.state.gamma_hat);
    evaluate(c, p, s);
}

void model_after_exchange(Instance *c) {
    double p[MAX_RULES], s[2];
    evaluate(c, p, s);
}

int model_step(Instance *c, double t, double h) {
    (void)t;
    ModelState *m = &c->v.state;
    double p[MAX_RULES], s[2];
    evaluate(c, p, s);
    if (B(compensation)) {
        double rate[2] = {R(gamma_v) * s[0], R(gamma_omega) * s[1]};
        for (int j = 0; j < m->rules; j++)
            for (int k = 0; k < 2; k++) m->gamma_hat[j][k] += h * (p[j] * rate[k]);
    }
    double all = 0.0, col[2] = {0.0, 0.0};
    for (int j = 0; j < m->rules; j++)
        for (int k = 0; k < 2; k++) col[k] += m->gamma_hat[j][k] * m->gamma_hat[j][k];
    all = col[0] + col[1];
    R(gamma_norm) = sqrt(all);
    R(gamma_norm_v) = sqrt(col[0]);
    R(gamma_norm_omega) = sqrt(col[1]);
    return 1;
}
