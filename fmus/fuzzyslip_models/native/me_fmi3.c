/*
 * The FMI 3.0 Model Exchange skeleton of the engine's small test models: the same model
 * functions and variable table (me_model.h) as me_fmi2.c, built with -DFUZZYSLIP_FMI3. FMI 3.0
 * adds the independent variable "time" (value reference N_REALS) and makes every event
 * indicator a variable (value references N_REALS + 1 + k). Only Float64 variables; the other
 * accessors report that no variable of their type exists, and what no native FMU of ours
 * offers answers fmi3Error (fmi3_not_offered.h). The state machine is the standard's (FMI 3.0
 * section 3.2): a call the mode does not allow is fmi3Error with a message, and leaves the
 * instance in the error mode.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "me_model.h"
#include "me_core.h"

#define VR_TIME N_REALS

static fmi3Status fail(MeInstance *m, const char *what, const char *detail) {
    if (m->log) {
        char text[512];
        snprintf(text, sizeof text, "%s: %s", what, detail);
        m->log(m->env, fmi3Error, "logStatusError", text);
    }
    m->mode = FAILED;
    return fmi3Error;
}

#define ENTER(function, allowed)                                                  \
    MeInstance *m = comp;                                                         \
    if (m == NULL) return fmi3Error;                                              \
    if (!(m->mode & (allowed))) return fail(m, function, mode_name(m->mode))

static fmi3Status not_offered(fmi3Instance comp, const char *function) {
    ENTER(function, ANY);
    return fail(m, function, "not offered by " MODEL_IDENTIFIER " (a Model Exchange FMU without clocks)");
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean logging, fmi3InstanceEnvironment environment,
                                          fmi3LogMessageCallback log) {
    (void)resources; (void)visible; (void)logging;
    if (token == NULL || strcmp(token, GUID) != 0) {
        if (log) log(environment, fmi3Error, "logStatusError", MODEL_IDENTIFIER ": the instantiation token must be " GUID);
        return NULL;
    }
    MeInstance *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    m->env = environment;
    m->log = log;
    snprintf(m->name, sizeof m->name, "%s", name ? name : MODEL_IDENTIFIER);
    start_values(m);
    return m;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean logging, fmi3Boolean event_mode_used,
                                         fmi3Boolean early_return_allowed, const fmi3ValueReference required[],
                                         size_t n_required, fmi3InstanceEnvironment environment,
                                         fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback update) {
    (void)name; (void)token; (void)resources; (void)visible; (void)logging; (void)event_mode_used;
    (void)early_return_allowed; (void)required; (void)n_required; (void)update;
    if (log) log(environment, fmi3Error, "logStatusError", MODEL_IDENTIFIER ": model exchange only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3SetDebugLogging(fmi3Instance comp, fmi3Boolean on, size_t n, const fmi3String categories[]) {
    (void)on; (void)n; (void)categories;
    ENTER("fmi3SetDebugLogging", ANY);
    return fmi3OK;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance comp, fmi3Boolean tol_defined, fmi3Float64 tol, fmi3Float64 start,
                                       fmi3Boolean stop_defined, fmi3Float64 stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ENTER("fmi3EnterInitializationMode", INSTANTIATED);
    m->time = start;
    m->mode = INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance comp) {
    ENTER("fmi3ExitInitializationMode", INITIALIZATION);
    exit_initialization(m);
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance comp) {
    ENTER("fmi3EnterEventMode", CONTINUOUS);
    m->mode = EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance comp) {
    ENTER("fmi3Terminate", EVENT | CONTINUOUS);
    m->mode = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance comp) {
    ENTER("fmi3Reset", ANY);
    start_values(m);
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_prior, fmi3Boolean *event,
                      fmi3Boolean *terminate, fmi3Boolean *early, fmi3Float64 *last) {
    (void)t; (void)h; (void)no_prior; (void)event; (void)terminate; (void)early; (void)last;
    return not_offered(c, "fmi3DoStep");
}
fmi3Status fmi3EnterStepMode(fmi3Instance c) { return not_offered(c, "fmi3EnterStepMode"); }

/* the value of Float64 variable `vr`: a Real, the time, or an event indicator */
static int float64_of(MeInstance *m, fmi3ValueReference vr, double *value) {
    if (vr < N_REALS) *value = m->r[vr];
    else if (vr == VR_TIME) *value = m->time;
    else if (vr <= VR_TIME + N_INDICATORS) {
        double z[N_INDICATORS + 1];
        model_indicators(m, z);
        *value = z[vr - VR_TIME - 1];
    } else return 0;
    return 1;
}

fmi3Status fmi3GetFloat64(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    ENTER("fmi3GetFloat64", ANY);
    if (nv != n) return fail(m, "fmi3GetFloat64", "one value per value reference expected");
    for (size_t i = 0; i < n; i++)
        if (!float64_of(m, vr[i], &v[i])) return fail(m, "fmi3GetFloat64", "no Float64 variable with this value reference");
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[],
                          size_t nv) {
    ENTER("fmi3SetFloat64", INSTANTIATED | INITIALIZATION | EVENT | CONTINUOUS);
    if (nv != n) return fail(m, "fmi3SetFloat64", "one value per value reference expected");
    const char *problem = set_reals(m, vr, n, v);
    return problem ? fail(m, "fmi3SetFloat64", problem) : fmi3OK;
}

/* Float64 only: any other accessor of a variable is a wrong value reference. */
#define NO_VARIABLES_OF(Type, ctype)                                                                        \
    fmi3Status fmi3Get##Type(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, ctype v[], size_t nv) { \
        (void)vr; (void)v; (void)nv;                                                                       \
        ENTER("fmi3Get" #Type, ANY);                                                                      \
        return n ? fail(m, "fmi3Get" #Type, "no variable of this type") : fmi3OK;                          \
    }                                                                                                      \
    fmi3Status fmi3Set##Type(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, const ctype v[],   \
                             size_t nv) {                                                                  \
        (void)vr; (void)v; (void)nv;                                                                       \
        ENTER("fmi3Set" #Type, ANY);                                                                      \
        return n ? fail(m, "fmi3Set" #Type, "no variable of this type") : fmi3OK;                          \
    }
NO_VARIABLES_OF(Float32, fmi3Float32)
NO_VARIABLES_OF(Int8, fmi3Int8)
NO_VARIABLES_OF(UInt8, fmi3UInt8)
NO_VARIABLES_OF(Int16, fmi3Int16)
NO_VARIABLES_OF(UInt16, fmi3UInt16)
NO_VARIABLES_OF(Int32, fmi3Int32)
NO_VARIABLES_OF(UInt32, fmi3UInt32)
NO_VARIABLES_OF(Int64, fmi3Int64)
NO_VARIABLES_OF(UInt64, fmi3UInt64)
NO_VARIABLES_OF(Boolean, fmi3Boolean)
NO_VARIABLES_OF(String, fmi3String)

fmi3Status fmi3GetFMUState(fmi3Instance comp, fmi3FMUState *state) {
    ENTER("fmi3GetFMUState", ANY);
    MeInstance *copy = *state ? (MeInstance *)*state : malloc(sizeof *copy);
    if (!copy) return fail(m, "fmi3GetFMUState", "out of memory");
    *copy = *m;
    *state = copy;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance comp, fmi3FMUState state) {
    ENTER("fmi3SetFMUState", ANY);
    if (!state) return fail(m, "fmi3SetFMUState", "no state given");
    *m = *(MeInstance *)state;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance comp, fmi3FMUState *state) {
    ENTER("fmi3FreeFMUState", ANY);
    free(*state);
    *state = NULL;
    return fmi3OK;
}


fmi3Status fmi3UpdateDiscreteStates(fmi3Instance comp, fmi3Boolean *needed, fmi3Boolean *terminate,
                                    fmi3Boolean *nominals_changed, fmi3Boolean *values_changed,
                                    fmi3Boolean *next_time_defined, fmi3Float64 *next_time) {
    ENTER("fmi3UpdateDiscreteStates", EVENT);
    int changed = update_discrete_states(m);
    *needed = fmi3False;
    *terminate = m->terminate ? fmi3True : fmi3False;
    *nominals_changed = fmi3False;
    *values_changed = changed ? fmi3True : fmi3False;
    *next_time_defined = isfinite(m->next_event) ? fmi3True : fmi3False;
    *next_time = isfinite(m->next_event) ? m->next_event : 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance comp) {
    ENTER("fmi3EnterContinuousTimeMode", EVENT);
    m->mode = CONTINUOUS;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance comp, fmi3Boolean no_prior, fmi3Boolean *enter_event,
                                       fmi3Boolean *terminate) {
    (void)no_prior;
    ENTER("fmi3CompletedIntegratorStep", CONTINUOUS);
    *enter_event = fmi3False;
    *terminate = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance comp, fmi3Float64 t) {
    ENTER("fmi3SetTime", EVENT | CONTINUOUS);
    set_time(m, t);
    return fmi3OK;
}

/* the continuous-time calls: the core's work, its problem (if any) as the error's message */
#define THROUGH_CORE(function, allowed, work)            \
    ENTER(#function, allowed);                           \
    const char *problem = work;                          \
    return problem ? fail(m, #function, problem) : fmi3OK

fmi3Status fmi3SetContinuousStates(fmi3Instance comp, const fmi3Float64 x[], size_t n) {
    THROUGH_CORE(fmi3SetContinuousStates, CONTINUOUS, set_states(m, x, n));
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance comp, fmi3Float64 dx[], size_t n) {
    THROUGH_CORE(fmi3GetContinuousStateDerivatives, RUNNING | TERMINATED | FAILED, get_derivatives(m, dx, n));
}

fmi3Status fmi3GetEventIndicators(fmi3Instance comp, fmi3Float64 z[], size_t n) {
    THROUGH_CORE(fmi3GetEventIndicators, RUNNING | TERMINATED | FAILED, get_indicators(m, z, n));
}

fmi3Status fmi3GetContinuousStates(fmi3Instance comp, fmi3Float64 x[], size_t n) {
    THROUGH_CORE(fmi3GetContinuousStates, RUNNING | TERMINATED | FAILED, get_states(m, x, n));
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance comp, fmi3Float64 nominals[], size_t n) {
    ENTER("fmi3GetNominalsOfContinuousStates", RUNNING | TERMINATED | FAILED);
    for (size_t i = 0; i < n; i++) nominals[i] = 1.0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance comp, size_t *n) {
    ENTER("fmi3GetNumberOfEventIndicators", ANY);
    *n = N_INDICATORS;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance comp, size_t *n) {
    ENTER("fmi3GetNumberOfContinuousStates", ANY);
    *n = N_STATES;
    return fmi3OK;
}

#define FMI3_OFFERS_MODEL_EXCHANGE
#define FMI3_ONLY_INTERFACE "model exchange only" /* how fmi3_not_offered.h refuses scheduled execution */
#include "fmi3_not_offered.h"
