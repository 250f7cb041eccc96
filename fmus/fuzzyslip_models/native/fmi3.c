/*
 * FMI 3.0 co-simulation API of the native twins (see component.h; built with
 * -DFUZZYSLIP_FMI3). Our components' Real, Integer, Boolean and String variables are
 * Float64, Int32, Boolean and String here; every other accessor reports that no variable of
 * its type exists. Model exchange, scheduled execution, clocks, event mode and derivatives
 * are not offered: those functions return fmi3Error with a message saying so (the library
 * exports every FMI 3.0 function, as the standard requires). As in fmi2.c, a call in a state
 * that does not allow it, a bad argument or a non-finite input is fmi3Error with a message
 * and leaves the instance in the error state.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "component.h"

/* FMI 3.0 wants exactly one independent variable: "time", after the component's variables */
#define VR_TIME NVARS

/* An error status: logged by the check that failed; the instance is in the error state. */
static fmi3Status error(Instance *c) {
    c->v.mode = MODE_ERROR;
    return fmi3Error;
}

/* Each function's allowed modes (FMI 3.0 section 4.2.4, without event mode) */
#define M_ANY MODE_ANY
#define M_GET MODE_ANY /* FMI 3.0 also allows getting in the instantiated state */
#define M_SET (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_RUNNING)
#define ENTER(function, allowed)                                   \
    Instance *c = comp;                                            \
    if (c == NULL) return fmi3Error;                               \
    if (!in_mode(c, function, allowed)) return error(c)

static fmi3Status not_offered(fmi3Instance comp, const char *function) {
    ENTER(function, M_ANY);
    log_error(c, "%s is not offered by %s (a co-simulation FMU without clocks or event mode)", function,
              MODEL_IDENTIFIER);
    return error(c);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance comp, fmi3Boolean on, size_t n, const fmi3String categories[]) {
    (void)on; (void)n; (void)categories;
    ENTER("fmi3SetDebugLogging", M_ANY);
    return fmi3OK;
}

/* A new instance (NULL after logging why, for a wrong token or event mode asked for). */
static Instance *new_instance(fmi3String name, fmi3String token, int event_mode_used, int model_exchange,
                              fmi3InstanceEnvironment environment, fmi3LogMessageCallback log) {
    if (token == NULL || strcmp(token, GUID) != 0 || event_mode_used) {
        if (log) log(environment, fmi3Error, "logStatusError",
                     event_mode_used ? MODEL_IDENTIFIER ": event mode is not supported"
                                     : MODEL_IDENTIFIER ": the instantiation token must be " GUID);
        return NULL;
    }
    Instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->cb.log = log;
    c->cb.environment = environment;
    snprintf(c->name, sizeof c->name, "%s", name ? name : MODEL_IDENTIFIER);
    c->v.model_exchange = model_exchange;
    reset_instance(c);
#ifdef MODEL_ENGINE
    if (!model_instantiate(c)) {
        free(c);
        return NULL;
    }
#endif
    return c;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean logging, fmi3Boolean event_mode_used,
                                         fmi3Boolean early_return_allowed, const fmi3ValueReference required[],
                                         size_t n_required, fmi3InstanceEnvironment environment,
                                         fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback update) {
    (void)resources; (void)visible; (void)logging; (void)early_return_allowed; (void)required; (void)n_required;
    (void)update;
    return new_instance(name, token, event_mode_used, 0, environment, log);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean logging, fmi3InstanceEnvironment environment,
                                          fmi3LogMessageCallback log) {
    (void)resources; (void)visible; (void)logging;
#ifdef MODEL_STATES
    return new_instance(name, token, 0, 1, environment, log);
#else
    (void)name; (void)token;
    if (log) log(environment, fmi3Error, "logStatusError", MODEL_IDENTIFIER ": co-simulation only");
    return NULL;
#endif
}

void fmi3FreeInstance(fmi3Instance comp) {
#ifdef MODEL_ENGINE
    if (comp != NULL) model_free((Instance *)comp);
#endif
    free(comp);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance comp, fmi3Boolean tolerance_defined, fmi3Float64 tolerance,
                                       fmi3Float64 start, fmi3Boolean stop_defined, fmi3Float64 stop) {
    (void)tolerance_defined; (void)tolerance; (void)stop_defined; (void)stop;
    ENTER("fmi3EnterInitializationMode", MODE_INSTANTIATED);
    c->v.start_time = c->v.time = start;
    memset(&c->v.state, 0, sizeof c->v.state);
    if (!configure_parameters(c)) return error(c);
    model_start(c, start);
    c->v.mode = MODE_INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance comp) {
    ENTER("fmi3ExitInitializationMode", MODE_INITIALIZATION);
    if (!c->v.configured && !configure_parameters(c)) return error(c);
    model_after_exchange(c);
    /* co-simulation has no event mode: straight into step mode; Model Exchange into event mode */
    c->v.mode = c->v.model_exchange ? MODE_EVENT : MODE_STEP;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance comp) {
#ifdef MODEL_STATES
    ENTER("fmi3EnterEventMode", MODE_CONTINUOUS); /* a co-simulation instance is never in it */
    c->v.mode = MODE_EVENT;
    return fmi3OK;
#else
    return not_offered(comp, "fmi3EnterEventMode");
#endif
}

fmi3Status fmi3Terminate(fmi3Instance comp) {
    ENTER("fmi3Terminate", MODE_RUNNING);
    c->v.mode = MODE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance comp) {
    ENTER("fmi3Reset", M_ANY);
    reset_instance(c);
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance comp, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_prior,
                      fmi3Boolean *event_handling_needed, fmi3Boolean *terminate, fmi3Boolean *early_return,
                      fmi3Float64 *last_successful_time) {
    (void)no_set_prior;
    ENTER("fmi3DoStep", MODE_STEP);
    *event_handling_needed = fmi3False;
    *terminate = fmi3False;
    *early_return = fmi3False;
    *last_successful_time = c->v.time;
    if (!valid_step(c, "fmi3DoStep", t, h)) return error(c);
    if (!c->v.configured && !configure_parameters(c)) return error(c); /* a tunable parameter changed */
    if (!model_step(c, t, h)) return error(c);
    *last_successful_time = c->v.time = t + h;
    return fmi3OK;
}

/* Step mode is entered from event mode, which these FMUs do not have. */
fmi3Status fmi3EnterStepMode(fmi3Instance c) { return not_offered(c, "fmi3EnterStepMode"); }

/* Float64 and Int32 hold our Real and Integer variables: the same checks on two arrays (a
 * Float64 input must also be finite). */
#define SCALAR_ACCESS(Type, ctype, array, is_type, special_get, check_value)                                 \
    fmi3Status fmi3Get##Type(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, ctype v[],           \
                             size_t n_values) {                                                              \
        ENTER("fmi3Get" #Type, M_GET);                                                                      \
        if (n_values != n) {                                                                                 \
            log_error(c, "fmi3Get" #Type ": %zu values for %zu scalar variables", n_values, n);             \
            return error(c);                                                                                 \
        }                                                                                                    \
        for (size_t i = 0; i < n; i++) {                                                                     \
            special_get                                                                                      \
            if (!valid_reference(c, vr[i], is_type, #Type, 0)) return error(c);                              \
            v[i] = (ctype)c->v.array[vr[i]];                                                                 \
        }                                                                                                    \
        return fmi3OK;                                                                                       \
    }                                                                                                        \
    fmi3Status fmi3Set##Type(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, const ctype v[],     \
                             size_t n_values) {                                                              \
        ENTER("fmi3Set" #Type, M_SET);                                                                      \
        if (n_values != n) {                                                                                 \
            log_error(c, "fmi3Set" #Type ": %zu values for %zu scalar variables", n_values, n);             \
            return error(c);                                                                                 \
        }                                                                                                    \
        for (size_t i = 0; i < n; i++) {                                                                     \
            if (!valid_reference(c, vr[i], is_type, #Type, 1) || !settable(c, "fmi3Set" #Type, vr[i]) ||      \
                !(check_value))                                                                              \
                return error(c);                                                                             \
            c->v.array[vr[i]] = v[i];                                                                        \
            changed(c, vr[i]);                                                                               \
        }                                                                                                    \
        return fmi3OK;                                                                                       \
    }

#ifdef MODEL_STATES
#define GET_DERIVATIVE                                                                                      \
    if (IS_DERIVATIVE(vr[i])) {                                                                             \
        if (!derivative_value(c, "fmi3GetFloat64", vr[i], &v[i])) return error(c);                         \
        continue;                                                                                           \
    }
#else
#define GET_DERIVATIVE
#endif
SCALAR_ACCESS(Float64, fmi3Float64, real, IS_REAL, if (vr[i] == VR_TIME) { v[i] = c->v.time; continue; } GET_DERIVATIVE,
              finite_input(c, "fmi3SetFloat64", vr[i], v[i]))
SCALAR_ACCESS(Int32, fmi3Int32, integer, IS_INTEGER, , 1)

fmi3Status fmi3GetBoolean(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, fmi3Boolean v[],
                          size_t n_values) {
    ENTER("fmi3GetBoolean", M_GET);
    for (size_t i = 0; i < n && i < n_values; i++) {
        if (!valid_reference(c, vr[i], IS_BOOLEAN, "Boolean", 0)) return error(c);
        v[i] = c->v.boolean[vr[i]] ? fmi3True : fmi3False;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, const fmi3Boolean v[],
                          size_t n_values) {
    ENTER("fmi3SetBoolean", M_SET);
    for (size_t i = 0; i < n && i < n_values; i++) {
        if (!valid_reference(c, vr[i], IS_BOOLEAN, "Boolean", 1) || !settable(c, "fmi3SetBoolean", vr[i]))
            return error(c);
        c->v.boolean[vr[i]] = v[i] != fmi3False;
        changed(c, vr[i]);
    }
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, fmi3String v[],
                         size_t n_values) {
    ENTER("fmi3GetString", M_GET);
    for (size_t i = 0; i < n && i < n_values; i++) {
        if (!valid_reference(c, vr[i], IS_STRING, "String", 0)) return error(c);
        v[i] = c->v.string[vr[i]];
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, const fmi3String v[],
                         size_t n_values) {
    ENTER("fmi3SetString", M_SET);
    for (size_t i = 0; i < n && i < n_values; i++)
        if (!valid_reference(c, vr[i], IS_STRING, "String", 1) || !settable(c, "fmi3SetString", vr[i]) ||
            !set_string(c, vr[i], v[i]))
            return error(c);
    return fmi3OK;
}

/* The types our components have no variables of. */
#define NO_VARIABLES_OF(Type, ctype)                                                                          \
    fmi3Status fmi3Get##Type(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, ctype v[], size_t nv) { \
        (void)v; (void)nv;                                                                                   \
        ENTER("fmi3Get" #Type, M_GET);                                                                      \
        if (n == 0) return fmi3OK;                                                                           \
        log_error(c, "no " #Type " variable with value reference %u", vr[0]);                                \
        return error(c);                                                                                     \
    }                                                                                                        \
    fmi3Status fmi3Set##Type(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, const ctype v[],     \
                             size_t nv) {                                                                    \
        (void)v; (void)nv;                                                                                   \
        ENTER("fmi3Set" #Type, M_SET);                                                                      \
        if (n == 0) return fmi3OK;                                                                           \
        log_error(c, "no " #Type " variable with value reference %u", vr[0]);                                \
        return error(c);                                                                                     \
    }

NO_VARIABLES_OF(Float32, fmi3Float32)
NO_VARIABLES_OF(Int8, fmi3Int8)
NO_VARIABLES_OF(UInt8, fmi3UInt8)
NO_VARIABLES_OF(Int16, fmi3Int16)
NO_VARIABLES_OF(UInt16, fmi3UInt16)
NO_VARIABLES_OF(UInt32, fmi3UInt32)
NO_VARIABLES_OF(Int64, fmi3Int64)
NO_VARIABLES_OF(UInt64, fmi3UInt64)

fmi3Status fmi3GetFMUState(fmi3Instance comp, fmi3FMUState *state) {
    ENTER("fmi3GetFMUState", M_ANY);
    Values *copy = copy_state(c, *state);
    if (!copy) return error(c);
    *state = copy;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance comp, fmi3FMUState state) {
    ENTER("fmi3SetFMUState", M_ANY);
    return restore_state(c, state) ? fmi3OK : error(c);
}

fmi3Status fmi3FreeFMUState(fmi3Instance comp, fmi3FMUState *state) {
    ENTER("fmi3FreeFMUState", M_ANY);
    free(*state);
    *state = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance comp, fmi3FMUState s, size_t *size) {
    (void)s;
    ENTER("fmi3SerializedFMUStateSize", M_ANY);
    *size = serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance comp, fmi3FMUState s, fmi3Byte b[], size_t n) {
    ENTER("fmi3SerializeFMUState", M_ANY);
    return serialize(c, s, b, n) ? fmi3OK : error(c);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance comp, const fmi3Byte b[], size_t n, fmi3FMUState *s) {
    ENTER("fmi3DeserializeFMUState", M_ANY);
    Values *copy = deserialize(c, b, n);
    if (!copy) return error(c);
    *s = copy;
    return fmi3OK;
}

#ifdef MODEL_STATES
/* Model Exchange (FMI 3.0 section 3): no event indicators, no time events; the host integrates
 * the states over continuous-time mode. */
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance comp, fmi3Boolean *needed, fmi3Boolean *terminate,
                                    fmi3Boolean *nominals_changed, fmi3Boolean *values_changed,
                                    fmi3Boolean *next_time_defined, fmi3Float64 *next_time) {
    ENTER("fmi3UpdateDiscreteStates", MODE_EVENT);
    *needed = *terminate = *nominals_changed = *values_changed = *next_time_defined = fmi3False;
    *next_time = 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance comp) {
    ENTER("fmi3EnterContinuousTimeMode", MODE_EVENT);
    c->v.mode = MODE_CONTINUOUS;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance comp, fmi3Boolean no_set_prior, fmi3Boolean *enter_event,
                                       fmi3Boolean *terminate) {
    (void)no_set_prior;
    ENTER("fmi3CompletedIntegratorStep", MODE_CONTINUOUS);
    *enter_event = *terminate = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance comp, fmi3Float64 t) {
    ENTER("fmi3SetTime", MODE_EVENT | MODE_CONTINUOUS);
    c->v.time = t;
    return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance comp, const fmi3Float64 x[], size_t n) {
    ENTER("fmi3SetContinuousStates", MODE_CONTINUOUS);
    return set_states(c, "fmi3SetContinuousStates", x, n) ? fmi3OK : error(c);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance comp, fmi3Float64 dx[], size_t n) {
    ENTER("fmi3GetContinuousStateDerivatives", M_GET);
    return derivatives_of(c, "fmi3GetContinuousStateDerivatives", dx, n) ? fmi3OK : error(c);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance comp, fmi3Float64 z[], size_t n) {
    (void)z;
    ENTER("fmi3GetEventIndicators", M_GET);
    if (n == 0) return fmi3OK;
    log_error(c, "fmi3GetEventIndicators: %zu indicators asked for, %s has none", n, MODEL_IDENTIFIER);
    return error(c);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance comp, fmi3Float64 x[], size_t n) {
    ENTER("fmi3GetContinuousStates", M_GET);
    return states_of(c, "fmi3GetContinuousStates", x, n) ? fmi3OK : error(c);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance comp, fmi3Float64 nominals[], size_t n) {
    ENTER("fmi3GetNominalsOfContinuousStates", M_GET);
    for (size_t i = 0; i < n; i++) nominals[i] = 1.0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance comp, size_t *n) {
    ENTER("fmi3GetNumberOfEventIndicators", M_ANY);
    *n = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance comp, size_t *n) {
    ENTER("fmi3GetNumberOfContinuousStates", M_ANY);
    *n = MODEL_STATES;
    return fmi3OK;
}
#define FMI3_OFFERS_MODEL_EXCHANGE
#define FMI3_ONLY_INTERFACE "co-simulation or Model Exchange only"
#else
#define FMI3_ONLY_INTERFACE "co-simulation only" /* how fmi3_not_offered.h refuses scheduled execution */
#endif
#define FMI3_OFFERS_SERIALIZATION
#include "fmi3_not_offered.h"
