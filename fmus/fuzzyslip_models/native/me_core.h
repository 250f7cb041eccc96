/*
 * The version-independent part of the Model Exchange test models' skeletons (me_fmi2.c,
 * me_fmi3.c), after the model's table (me_model.h): the modes of the state machine and the
 * work behind the calls both FMI versions share. Each check returns NULL when all is well,
 * else what is wrong (the API then answers an error status with it and enters FAILED).
 */
#ifndef FUZZYSLIP_ME_CORE_H
#define FUZZYSLIP_ME_CORE_H

#include <math.h>
#include <string.h>

enum { INSTANTIATED = 1, INITIALIZATION = 2, EVENT = 4, CONTINUOUS = 8, TERMINATED = 16, FAILED = 32 };
#define ANY (INSTANTIATED | INITIALIZATION | EVENT | CONTINUOUS | TERMINATED | FAILED)
#define RUNNING (INITIALIZATION | EVENT | CONTINUOUS)

static const char *mode_name(int mode) {
    static const char *names[] = {"instantiated", "initialization", "event", "continuous-time", "terminated", "error"};
    int i = 0;
    while (mode > 1) { mode >>= 1; i++; }
    return names[i];
}

static void start_values(MeInstance *m) {
    memcpy(m->r, START, sizeof m->r);
    m->time = 0.0;
    m->next_event = INFINITY;
    m->terminate = 0;
    m->mode = INSTANTIATED;
}

/* End of initialization: the model's discrete values and first time event, the derivatives. */
static void exit_initialization(MeInstance *m) {
    model_initialize(m);
    model_derivatives(m);
    m->mode = EVENT;
}

static const char *set_reals(MeInstance *m, const unsigned vr[], size_t n, const double v[]) {
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REALS || !IS_SETTABLE[vr[i]]) return "the value reference is not a settable variable";
        if (m->mode & (EVENT | CONTINUOUS) && !IS_TUNABLE[vr[i]])
            return "a fixed parameter cannot change after initialization";
        m->r[vr[i]] = v[i];
    }
    model_derivatives(m); /* the outputs follow the inputs at once (direct feedthrough) */
    return NULL;
}

static const char *set_states(MeInstance *m, const double x[], size_t n) {
    if (n != N_STATES) return STATES_TEXT " states expected";
    for (size_t i = 0; i < n; i++) m->r[STATES[i]] = x[i];
    model_derivatives(m);
    return NULL;
}

static const char *get_states(MeInstance *m, double x[], size_t n) {
    if (n != N_STATES) return STATES_TEXT " states expected";
    for (size_t i = 0; i < n; i++) x[i] = m->r[STATES[i]];
    return NULL;
}

static const char *get_derivatives(MeInstance *m, double dx[], size_t n) {
    if (n != N_STATES) return STATES_TEXT " states expected";
    model_derivatives(m);
    for (size_t i = 0; i < n; i++) dx[i] = m->r[DERIVATIVES[i]];
    return NULL;
}

static const char *get_indicators(MeInstance *m, double z[], size_t n) {
    if (n != N_INDICATORS) return INDICATORS_TEXT " indicators expected";
    model_indicators(m, z);
    return NULL;
}

static void set_time(MeInstance *m, double t) {
    m->time = t;
    model_derivatives(m);
}

/* One event iteration (the model needs no second one): 1 if a continuous state changed. */
static int update_discrete_states(MeInstance *m) {
    int changed = model_event(m);
    model_derivatives(m);
    return changed;
}

#endif
