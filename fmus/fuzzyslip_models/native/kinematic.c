/*
 * NativeKinematicController: fuzzyslip_models/kinematic.py and the KinematicController
 * component in C (paper eq. 5-6), sampled: outputs from the inputs present at the step.
 */
#include <math.h>

#include "component.h"

static double wrap_angle(double angle) { /* to (-pi, pi], as kinematic.wrap_angle */
    double wrapped = fmod(angle + M_PI, 2.0 * M_PI);
    if (wrapped <= 0.0) wrapped += 2.0 * M_PI;
    return wrapped - M_PI;
}

int model_configure(Instance *c) {
    const int gains[] = {VR_k_F, VR_k_L, VR_k_o};
    for (int i = 0; i < 3; i++)
        if (!(c->v.real[gains[i]] >= 0.0)) return invalid_real(c, gains[i], "must be >= 0");
    return 1;
}

static void command(Instance *c) {
    double e_x = R(x_d) - R(x), e_y = R(y_d) - R(y), e_phi = R(phi_d) - R(phi);
    double co = cos(R(phi)), si = sin(R(phi));
    R(e_x) = e_x; R(e_y) = e_y; R(e_phi) = e_phi;
    R(e_F) = co * e_x + si * e_y;
    R(e_L) = -si * e_x + co * e_y;
    R(e_O) = wrap_angle(e_phi);
    R(v_cmd) = R(k_F) * R(e_F) + R(v_d) * cos(R(e_O));
    R(omega_cmd) = R(omega_d) + R(k_L) * R(e_L) * R(v_d) + R(k_o) * R(v_d) * sin(R(e_O));
}

void model_after_exchange(Instance *c) {
    command(c);
    c->v.state.previous_v = R(v_cmd);
    c->v.state.previous_omega = R(omega_cmd);
    R(v_cmd_dot) = R(omega_cmd_dot) = 0.0;
}

void model_start(Instance *c, double start_time) {
    (void)start_time;
    model_after_exchange(c);
}

int model_step(Instance *c, double t, double h) {
    (void)t;
    command(c);
    R(v_cmd_dot) = (R(v_cmd) - c->v.state.previous_v) / h;
    R(omega_cmd_dot) = (R(omega_cmd) - c->v.state.previous_omega) / h;
    c->v.state.previous_v = R(v_cmd);
    c->v.state.previous_omega = R(omega_cmd);
    return 1;
}
