/*
 * FMI 3.0 co-simulation API of the native twins (see component.h; built with
 * -DFUZZYSLIP_FMI3). Our components' Real, Integer, Boolean and String variables are
 * Float64, Int32, Boolean and String here; every other accessor reports that no variable of
 * its type exists. Model exchange, scheduled execution, clocks, event mode and derivatives
 * are not offered: those functions return fmi3Error with a message saying so (the library
 * exports every FMI 3.0 function, as the standard requires).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "component.h"

/* FMI 3.0 wants exactly one independent variable: "time", after the component's variables */
#define VR_TIME NVARS

void log_error(Instance *c, const char *fmt, ...) {
    char buf[1024];
    va_list args;
    va_start(args, fmt);
    vsnprintf(buf, sizeof buf, fmt, args);
    va_end(args);
    if (c->cb.log) c->cb.log(c->cb.environment, fmi3Error, "logStatusError", buf);
}

static fmi3Status not_offered(fmi3Instance comp, const char *function) {
    log_error(comp, "%s is not offered by %s (a co-simulation FMU without clocks or event mode)", function,
              MODEL_IDENTIFIER);
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String categories[]) {
    (void)c; (void)on; (void)n; (void)categories;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean logging, fmi3Boolean event_mode_used,
                                         fmi3Boolean early_return_allowed, const fmi3ValueReference required[],
                                         size_t n_required, fmi3InstanceEnvironment environment,
                                         fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback update) {
    (void)resources; (void)visible; (void)logging; (void)early_return_allowed; (void)required; (void)n_required;
    (void)update;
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
    start_values(c);
    return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean logging, fmi3InstanceEnvironment environment,
                                          fmi3LogMessageCallback log) {
    (void)name; (void)token; (void)resources; (void)visible; (void)logging;
    if (log) log(environment, fmi3Error, "logStatusError", MODEL_IDENTIFIER ": co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                               fmi3Boolean visible, fmi3Boolean logging,
                                               fmi3InstanceEnvironment environment, fmi3LogMessageCallback log,
                                               fmi3ClockUpdateCallback clock_update,
                                               fmi3LockPreemptionCallback lock, fmi3UnlockPreemptionCallback unlock) {
    (void)name; (void)token; (void)resources; (void)visible; (void)logging; (void)clock_update; (void)lock;
    (void)unlock;
    if (log) log(environment, fmi3Error, "logStatusError", MODEL_IDENTIFIER ": co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance comp, fmi3Boolean tolerance_defined, fmi3Float64 tolerance,
                                       fmi3Float64 start, fmi3Boolean stop_defined, fmi3Float64 stop) {
    (void)tolerance_defined; (void)tolerance; (void)stop_defined; (void)stop;
    Instance *c = comp;
    c->v.start_time = c->v.time = start;
    memset(&c->v.state, 0, sizeof c->v.state);
    if (!configure_parameters(c)) return fmi3Error;
    model_start(c, start);
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance comp) {
    Instance *c = comp;
    if (!c->v.configured && !configure_parameters(c)) return fmi3Error;
    model_after_exchange(c);
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c) { return not_offered(c, "fmi3EnterEventMode"); }
fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c) { return not_offered(c, "fmi3Reset"); }

fmi3Status fmi3DoStep(fmi3Instance comp, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_prior,
                      fmi3Boolean *event_handling_needed, fmi3Boolean *terminate, fmi3Boolean *early_return,
                      fmi3Float64 *last_successful_time) {
    (void)no_set_prior;
    Instance *c = comp;
    *event_handling_needed = fmi3False;
    *terminate = fmi3False;
    *early_return = fmi3False;
    *last_successful_time = t;
    if (!c->v.configured && !configure_parameters(c)) return fmi3Error; /* a tunable parameter changed */
    if (!model_step(c, t, h)) return fmi3Error;
    *last_successful_time = c->v.time = t + h;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance c) { (void)c; return fmi3OK; }

/* Float64 and Int32 hold our Real and Integer variables: the same checks on two arrays. */
#define SCALAR_ACCESS(Type, ctype, array, is_type, special_get)                                              \
    fmi3Status fmi3Get##Type(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, ctype v[],           \
                             size_t n_values) {                                                              \
        Instance *c = comp;                                                                                  \
        if (n_values != n) {                                                                                 \
            log_error(c, "fmi3Get" #Type ": %zu values for %zu scalar variables", n_values, n);             \
            return fmi3Error;                                                                                \
        }                                                                                                    \
        for (size_t i = 0; i < n; i++) {                                                                     \
            special_get                                                                                      \
            if (!valid_reference(c, vr[i], is_type, #Type, 0)) return fmi3Error;                             \
            v[i] = (ctype)c->v.array[vr[i]];                                                                 \
        }                                                                                                    \
        return fmi3OK;                                                                                       \
    }                                                                                                        \
    fmi3Status fmi3Set##Type(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, const ctype v[],     \
                             size_t n_values) {                                                              \
        Instance *c = comp;                                                                                  \
        if (n_values != n) {                                                                                 \
            log_error(c, "fmi3Set" #Type ": %zu values for %zu scalar variables", n_values, n);             \
            return fmi3Error;                                                                                \
        }                                                                                                    \
        for (size_t i = 0; i < n; i++) {                                                                     \
            if (!valid_reference(c, vr[i], is_type, #Type, 1)) return fmi3Error;                             \
            c->v.array[vr[i]] = v[i];                                                                        \
            changed(c, vr[i]);                                                                               \
        }                                                                                                    \
        return fmi3OK;                                                                                       \
    }

SCALAR_ACCESS(Float64, fmi3Float64, real, IS_REAL, if (vr[i] == VR_TIME) { v[i] = c->v.time; continue; })
SCALAR_ACCESS(Int32, fmi3Int32, integer, IS_INTEGER, )

fmi3Status fmi3GetBoolean(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, fmi3Boolean v[],
                          size_t n_values) {
    Instance *c = comp;
    for (size_t i = 0; i < n && i < n_values; i++) {
        if (!valid_reference(c, vr[i], IS_BOOLEAN, "Boolean", 0)) return fmi3Error;
        v[i] = c->v.boolean[vr[i]] ? fmi3True : fmi3False;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, const fmi3Boolean v[],
                          size_t n_values) {
    Instance *c = comp;
    for (size_t i = 0; i < n && i < n_values; i++) {
        if (!valid_reference(c, vr[i], IS_BOOLEAN, "Boolean", 1)) return fmi3Error;
        c->v.boolean[vr[i]] = v[i] != fmi3False;
        changed(c, vr[i]);
    }
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, fmi3String v[],
                         size_t n_values) {
    Instance *c = comp;
    for (size_t i = 0; i < n && i < n_values; i++) {
        if (!valid_reference(c, vr[i], IS_STRING, "String", 0)) return fmi3Error;
        v[i] = c->v.string[vr[i]];
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, const fmi3String v[],
                         size_t n_values) {
    Instance *c = comp;
    for (size_t i = 0; i < n && i < n_values; i++)
        if (!valid_reference(c, vr[i], IS_STRING, "String", 1) || !set_string(c, vr[i], v[i])) return fmi3Error;
    return fmi3OK;
}

/* The types our components have no variables of. */
#define NO_VARIABLES_OF(Type, ctype)                                                                          \
    fmi3Status fmi3Get##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t n, ctype v[], size_t nv) { \
        (void)v; (void)nv;                                                                                   \
        if (n == 0) return fmi3OK;                                                                           \
        log_error(c, "no " #Type " variable with value reference %u", vr[0]);                                \
        return fmi3Error;                                                                                    \
    }                                                                                                        \
    fmi3Status fmi3Set##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const ctype v[],        \
                             size_t nv) {                                                                    \
        (void)v; (void)nv;                                                                                   \
        if (n == 0) return fmi3OK;                                                                           \
        log_error(c, "no " #Type " variable with value reference %u", vr[0]);                                \
        return fmi3Error;                                                                                    \
    }

NO_VARIABLES_OF(Float32, fmi3Float32)
NO_VARIABLES_OF(Int8, fmi3Int8)
NO_VARIABLES_OF(UInt8, fmi3UInt8)
NO_VARIABLES_OF(Int16, fmi3Int16)
NO_VARIABLES_OF(UInt16, fmi3UInt16)
NO_VARIABLES_OF(UInt32, fmi3UInt32)
NO_VARIABLES_OF(Int64, fmi3Int64)
NO_VARIABLES_OF(UInt64, fmi3UInt64)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, size_t sizes[], fmi3Binary v[],
                         size_t nv) {
    (void)vr; (void)n; (void)sizes; (void)v; (void)nv;
    return not_offered(c, "fmi3GetBinary");
}
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                         const fmi3Binary v[], size_t nv) {
    (void)vr; (void)n; (void)sizes; (void)v; (void)nv;
    return not_offered(c, "fmi3SetBinary");
}
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Clock v[]) {
    (void)vr; (void)n; (void)v;
    return not_offered(c, "fmi3GetClock");
}
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Clock v[]) {
    (void)vr; (void)n; (void)v;
    return not_offered(c, "fmi3SetClock");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n) {
    (void)vr; (void)n;
    return not_offered(c, "fmi3GetNumberOfVariableDependencies");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent, size_t element[],
                                       fmi3ValueReference independent[], size_t independent_element[],
                                       fmi3DependencyKind kinds[], size_t n) {
    (void)dependent; (void)element; (void)independent; (void)independent_element; (void)kinds; (void)n;
    return not_offered(c, "fmi3GetVariableDependencies");
}

fmi3Status fmi3GetFMUState(fmi3Instance comp, fmi3FMUState *state) {
    Values *copy = copy_state(comp, *state);
    if (!copy) return fmi3Error;
    *state = copy;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance comp, fmi3FMUState state) {
    return restore_state(comp, state) ? fmi3OK : fmi3Error;
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state) {
    (void)c;
    free(*state);
    *state = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState s, size_t *size) {
    (void)c; (void)s;
    *size = serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance comp, fmi3FMUState s, fmi3Byte b[], size_t n) {
    return serialize(comp, s, b, n) ? fmi3OK : fmi3Error;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance comp, const fmi3Byte b[], size_t n, fmi3FMUState *s) {
    Values *copy = deserialize(comp, b, n);
    if (!copy) return fmi3Error;
    *s = copy;
    return fmi3OK;
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t n_unknowns,
                                        const fmi3ValueReference knowns[], size_t n_knowns, const fmi3Float64 seed[],
                                        size_t n_seed, fmi3Float64 sensitivity[], size_t n_sensitivity) {
    (void)unknowns; (void)n_unknowns; (void)knowns; (void)n_knowns; (void)seed; (void)n_seed; (void)sensitivity;
    (void)n_sensitivity;
    return not_offered(c, "fmi3GetDirectionalDerivative");
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t n_unknowns,
                                    const fmi3ValueReference knowns[], size_t n_knowns, const fmi3Float64 seed[],
                                    size_t n_seed, fmi3Float64 sensitivity[], size_t n_sensitivity) {
    (void)unknowns; (void)n_unknowns; (void)knowns; (void)n_knowns; (void)seed; (void)n_seed; (void)sensitivity;
    (void)n_sensitivity;
    return not_offered(c, "fmi3GetAdjointDerivative");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) { return not_offered(c, "fmi3EnterConfigurationMode"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) { return not_offered(c, "fmi3ExitConfigurationMode"); }

fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[],
                                  fmi3IntervalQualifier q[]) {
    (void)vr; (void)n; (void)v; (void)q;
    return not_offered(c, "fmi3GetIntervalDecimal");
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier q[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions; (void)q;
    return not_offered(c, "fmi3GetIntervalFraction");
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[]) {
    (void)vr; (void)n; (void)v;
    return not_offered(c, "fmi3GetShiftDecimal");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    return not_offered(c, "fmi3GetShiftFraction");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[]) {
    (void)vr; (void)n; (void)v;
    return not_offered(c, "fmi3SetIntervalDecimal");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    return not_offered(c, "fmi3SetIntervalFraction");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[]) {
    (void)vr; (void)n; (void)v;
    return not_offered(c, "fmi3SetShiftDecimal");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    return not_offered(c, "fmi3SetShiftFraction");
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) { return not_offered(c, "fmi3EvaluateDiscreteStates"); }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *needed, fmi3Boolean *terminate,
                                    fmi3Boolean *nominals_changed, fmi3Boolean *values_changed,
                                    fmi3Boolean *next_time_defined, fmi3Float64 *next_time) {
    (void)needed; (void)terminate; (void)nominals_changed; (void)values_changed; (void)next_time_defined;
    (void)next_time;
    return not_offered(c, "fmi3UpdateDiscreteStates");
}
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { return not_offered(c, "fmi3EnterContinuousTimeMode"); }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean no_set_prior, fmi3Boolean *enter_event,
                                       fmi3Boolean *terminate) {
    (void)no_set_prior; (void)enter_event; (void)terminate;
    return not_offered(c, "fmi3CompletedIntegratorStep");
}
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { (void)t; return not_offered(c, "fmi3SetTime"); }
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    return not_offered(c, "fmi3SetContinuousStates");
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t n) {
    (void)dx; (void)n;
    return not_offered(c, "fmi3GetContinuousStateDerivatives");
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t n) {
    (void)z; (void)n;
    return not_offered(c, "fmi3GetEventIndicators");
}
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    return not_offered(c, "fmi3GetContinuousStates");
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t n) {
    (void)nominals; (void)n;
    return not_offered(c, "fmi3GetNominalsOfContinuousStates");
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) {
    (void)n;
    return not_offered(c, "fmi3GetNumberOfEventIndicators");
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    (void)n;
    return not_offered(c, "fmi3GetNumberOfContinuousStates");
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 orders[],
                                    fmi3Float64 v[], size_t nv) {
    (void)vr; (void)n; (void)orders; (void)v; (void)nv;
    return not_offered(c, "fmi3GetOutputDerivatives");
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clock, fmi3Float64 t) {
    (void)clock; (void)t;
    return not_offered(c, "fmi3ActivateModelPartition");
}
