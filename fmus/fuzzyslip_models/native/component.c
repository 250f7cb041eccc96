/*
 * The part of the native twins' skeleton that no FMI version changes (see component.h):
 * start values, parameter checks, value-reference checks, string storage and the
 * serialized state. fmi2.c and fmi3.c are the two APIs over it.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "component.h"

/* how a parameter is named in messages: as in the FMU, where a composed FMU prefixes a part's */
#ifndef PARAMETER_PREFIX
#define PARAMETER_PREFIX ""
#endif

void log_error(Instance *c, const char *fmt, ...) {
    char buf[1024];
    va_list args;
    va_start(args, fmt);
    vsnprintf(buf, sizeof buf, fmt, args);
    va_end(args);
#if defined(FUZZYSLIP_FMI3)
    if (c->cb.log) c->cb.log(c->cb.environment, fmi3Error, "logStatusError", buf);
#else
    if (c->cb.logger) c->cb.logger(c->cb.componentEnvironment, c->name, fmi2Error, "logStatusError", "%s", buf);
#endif
}

int invalid_real(Instance *c, int vr, const char *rule) {
    /* the shortest digits that read back as the same double, as Python's repr */
    char value[32];
    for (int digits = 1; digits <= 17; digits++) {
        snprintf(value, sizeof value, "%.*g", digits, c->v.real[vr]);
        if (strtod(value, NULL) == c->v.real[vr] || !isfinite(c->v.real[vr])) break;
    }
    log_error(c, "parameter '" PARAMETER_PREFIX "%s' = %s is invalid: %s", NAMES[vr], value, rule);
    return 0;
}

int invalid_string(Instance *c, int vr, const char *rule) {
    log_error(c, "parameter '" PARAMETER_PREFIX "%s' = '%s' is invalid: %s", NAMES[vr], c->v.string[vr], rule);
    return 0;
}

void start_values(Instance *c) {
    for (int i = 0; i < NVARS; i++) {
        c->v.real[i] = START_REAL[i];
        c->v.integer[i] = START_INT[i];
        c->v.boolean[i] = START_BOOL[i];
        snprintf(c->v.string[i], STRING_SIZE, "%s", START_STRING[i]);
    }
}

void reset_instance(Instance *c) {
    int model_exchange = c->v.model_exchange; /* the interface it was instantiated for stays */
    memset(&c->v, 0, sizeof c->v);
    start_values(c);
    c->v.mode = MODE_INSTANTIATED;
    c->v.model_exchange = model_exchange;
}

static const char *mode_name(int mode) {
    switch (mode) {
    case MODE_INSTANTIATED: return "instantiated";
    case MODE_INITIALIZATION: return "initialization mode";
    case MODE_STEP: return FMI_MAJOR[0] == '3' ? "step mode" : "step complete";
    case MODE_TERMINATED: return "terminated";
    case MODE_EVENT: return "event mode";
    case MODE_CONTINUOUS: return "continuous-time mode";
    default: return "error";
    }
}

int in_mode(Instance *c, const char *function, int allowed) {
    if (c->v.mode & allowed) return 1;
    char names[128] = "";
    for (int mode = MODE_INSTANTIATED; mode <= MODE_CONTINUOUS; mode <<= 1)
        if (allowed & mode)
            snprintf(names + strlen(names), sizeof names - strlen(names), "%s%s", names[0] ? ", " : "",
                     mode_name(mode));
    log_error(c, "%s is not allowed in state '%s' (only in: %s)", function, mode_name(c->v.mode),
              names[0] ? names : "no state of this FMU");
    return 0;
}

int valid_step(Instance *c, const char *function, double t, double h) {
    if (!(h > 0.0) || !isfinite(h)) {
        log_error(c, "%s: communicationStepSize = %g must be a finite number > 0", function, h);
        return 0;
    }
    if (!(fabs(t - c->v.time) <= 1e-12 * fmax(fabs(t), fabs(c->v.time)))) {
        log_error(c, "%s: currentCommunicationPoint = %.17g is not the instance's time %.17g (a step must start "
                  "where the last one ended, or where a restored FMU state was taken)", function, t, c->v.time);
        return 0;
    }
    return 1;
}

int settable(Instance *c, const char *function, unsigned vr) {
    if (IS_PARAMETER[vr] && !IS_TUNABLE[vr] && !(c->v.mode & (MODE_INSTANTIATED | MODE_INITIALIZATION))) {
        log_error(c, "%s: parameter '%s' is fixed: it can be set only before fmi%sExitInitializationMode", function,
                  NAMES[vr], FMI_MAJOR);
        return 0;
    }
    return 1;
}

int finite_input(Instance *c, const char *function, unsigned vr, double value) {
    if (IS_INPUT[vr] && !isfinite(value)) {
        log_error(c, "%s: input '%s' = %g at t = %.17g: inputs must be finite numbers (the input keeps %.17g)",
                  function, NAMES[vr], value, c->v.time, c->v.real[vr]);
        return 0;
    }
    return 1;
}

int configure_parameters(Instance *c) {
    for (int i = 0; i < NVARS; i++)
        if (IS_PARAMETER[i] && IS_REAL[i]) {
            if (!isfinite(c->v.real[i])) return invalid_real(c, i, "must be a finite number");
            if (c->v.real[i] < MIN_REAL[i] || c->v.real[i] > MAX_REAL[i]) {
                char rule[96]; /* the range of the modelDescription's min and max */
                snprintf(rule, sizeof rule, "must be in [%g, %g]", MIN_REAL[i], MAX_REAL[i]);
                return invalid_real(c, i, rule);
            }
        }
    if (!model_configure(c)) return 0;
    c->v.configured = 1;
    return 1;
}

int valid_reference(Instance *c, unsigned vr, const int *is_type, const char *type, int writing) {
    if (vr >= NVARS || !is_type[vr]) {
        log_error(c, "no %s variable with value reference %u", type, vr);
        return 0;
    }
    if (writing && IS_OUTPUT[vr]) {
        log_error(c, "'%s' is an output and cannot be set", NAMES[vr]);
        return 0;
    }
    return 1;
}

void changed(Instance *c, unsigned vr) {
    if (IS_PARAMETER[vr]) c->v.configured = 0;
#ifdef MODEL_INPUTS_CHANGED /* a model with direct feedthrough: its outputs follow its inputs at once */
    else
        model_inputs_changed(c);
#endif
}

int set_string(Instance *c, unsigned vr, const char *value) {
    if (value == NULL || strlen(value) >= STRING_SIZE) {
        log_error(c, "parameter '%s': the string must be at most %d characters", NAMES[vr], STRING_SIZE - 1);
        return 0;
    }
    snprintf(c->v.string[vr], STRING_SIZE, "%s", value);
    changed(c, vr);
    return 1;
}

Values *copy_state(Instance *c, void *existing) {
    Values *copy = existing != NULL ? (Values *)existing : malloc(sizeof(Values));
    if (copy) memcpy(copy, &c->v, sizeof(Values));
    return copy;
}

int restore_state(Instance *c, const void *state) {
    if (state == NULL) {
        log_error(c, "setting the state: no state given");
        return 0;
    }
    memcpy(&c->v, state, sizeof(Values));
    return 1;
}

static const size_t HEADER = sizeof(GUID);

size_t serialized_size(void) { return HEADER + sizeof(Values); }

int serialize(Instance *c, const Values *state, unsigned char *bytes, size_t n) {
    if (n < serialized_size()) {
        log_error(c, "serializing the state: the buffer holds %zu bytes, the state needs %zu", n, serialized_size());
        return 0;
    }
    memcpy(bytes, GUID, HEADER);
    memcpy(bytes + HEADER, state, sizeof(Values));
    return 1;
}

Values *deserialize(Instance *c, const unsigned char *bytes, size_t n) {
    if (n != serialized_size() || memcmp(bytes, GUID, HEADER) != 0) {
        log_error(c, "deserializing the state: these bytes are not a state of this %s build", MODEL_IDENTIFIER);
        return NULL;
    }
    Values *copy = malloc(sizeof(Values));
    if (copy) memcpy(copy, bytes + HEADER, sizeof(Values));
    return copy;
}

#ifdef MODEL_STATES
static int state_count(Instance *c, const char *function, size_t n) {
    if (n == MODEL_STATES) return 1;
    log_error(c, "%s: %zu states given, %s has %d", function, n, MODEL_IDENTIFIER, MODEL_STATES);
    return 0;
}

int states_of(Instance *c, const char *function, double x[], size_t n) {
    if (!state_count(c, function, n)) return 0;
    model_get_states(c, x);
    return 1;
}

int set_states(Instance *c, const char *function, const double x[], size_t n) {
    if (!state_count(c, function, n)) return 0;
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i])) {
            log_error(c, "%s: state %zu = %g at t = %.17g: states must be finite", function, i, x[i], c->v.time);
            return 0;
        }
    model_set_states(c, x);
    return 1;
}

int derivatives_of(Instance *c, const char *function, double dx[], size_t n) {
    if (!state_count(c, function, n)) return 0;
    if (!c->v.configured && !configure_parameters(c)) return 0; /* a tunable parameter changed */
    model_get_derivatives(c, dx);
    return 1;
}

int derivative_value(Instance *c, const char *function, unsigned vr, double *value) {
    double dx[MODEL_STATES];
    if (!derivatives_of(c, function, dx, MODEL_STATES)) return 0;
    *value = dx[vr - VR_FIRST_DERIVATIVE];
    return 1;
}
#endif
