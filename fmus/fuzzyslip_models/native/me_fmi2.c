/*
 * An FMI 2.0 Model Exchange skeleton for the engine's small test models
 * (fuzzyslip.models.trivial_fmus, MeModel): the model file gives the variable table
 * (me_model.h: N_REALS, N_STATES, N_INDICATORS, START, STATES, DERIVATIVES, IS_SETTABLE,
 * IS_TUNABLE) and four functions: model_derivatives (the derivative variables from the
 * states, parameters, inputs and time), model_indicators, model_initialize (at the end of
 * initialization: discrete values and the first time event) and model_event (one event
 * iteration at the instance's time). Every variable is a Real, by value reference.
 *
 * The state machine is the standard's (FMI 2.0 section 3.2.3): a call the current mode does
 * not allow is fmi2Error with a message naming the function and the mode, and every error
 * leaves the instance in the error mode.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "me_model.h"
#include "me_core.h"

static fmi2Status fail(MeInstance *m, const char *what, const char *detail) {
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, fmi2Error, "logStatusError", "%s: %s", what, detail);
    m->mode = FAILED;
    return fmi2Error;
}

#define ENTER(function, allowed)                                                                  \
    MeInstance *m = comp;                                                                         \
    if (m == NULL) return fmi2Error;                                                              \
    if (!(m->mode & (allowed)))                                                                   \
        return fail(m, function, mode_name(m->mode))


const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)resources; (void)visible; (void)logging;
    if (type != fmi2ModelExchange || guid == NULL || strcmp(guid, GUID) != 0) {
        if (cb && cb->logger)
            cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                       "%s: model exchange only, and the GUID must be %s", MODEL_IDENTIFIER, GUID);
        return NULL;
    }
    MeInstance *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    if (cb) m->cb = *cb;
    snprintf(m->name, sizeof m->name, "%s", name ? name : MODEL_IDENTIFIER);
    start_values(m);
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)on; (void)n; (void)cats;
    ENTER("fmi2SetDebugLogging", ANY);
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ENTER("fmi2SetupExperiment", INSTANTIATED);
    m->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    ENTER("fmi2EnterInitializationMode", INSTANTIATED);
    m->mode = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    ENTER("fmi2ExitInitializationMode", INITIALIZATION);
    exit_initialization(m);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    ENTER("fmi2Terminate", EVENT | CONTINUOUS);
    m->mode = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    ENTER("fmi2Reset", ANY);
    start_values(m);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    ENTER("fmi2GetReal", RUNNING | TERMINATED | FAILED);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REALS) return fail(m, "fmi2GetReal", "no Real variable with this value reference");
        value[i] = m->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    ENTER("fmi2SetReal", INSTANTIATED | INITIALIZATION | EVENT | CONTINUOUS);
    const char *problem = set_reals(m, vr, n, value);
    return problem ? fail(m, "fmi2SetReal", problem) : fmi2OK;
}

/* Only Reals in these models: any other type is a wrong value reference. */
#define NO_VARIABLES(function, ctype)                                                             \
    fmi2Status function(fmi2Component comp, const fmi2ValueReference vr[], size_t n, ctype v[]) {   \
        (void)vr; (void)v;                                                                        \
        ENTER(#function, ANY);                                                                    \
        return n ? fail(m, #function, "the model has no variable of this type") : fmi2OK;           \
    }
NO_VARIABLES(fmi2GetInteger, fmi2Integer)
NO_VARIABLES(fmi2GetBoolean, fmi2Boolean)
NO_VARIABLES(fmi2GetString, fmi2String)
NO_VARIABLES(fmi2SetInteger, const fmi2Integer)
NO_VARIABLES(fmi2SetBoolean, const fmi2Boolean)
NO_VARIABLES(fmi2SetString, const fmi2String)

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    ENTER("fmi2GetFMUstate", ANY);
    MeInstance *copy = *state ? (MeInstance *)*state : malloc(sizeof *copy);
    if (!copy) return fail(m, "fmi2GetFMUstate", "out of memory");
    *copy = *m;
    *state = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    ENTER("fmi2SetFMUstate", ANY);
    if (!state) return fail(m, "fmi2SetFMUstate", "no state given");
    *m = *(MeInstance *)state;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    ENTER("fmi2FreeFMUstate", ANY);
    free(*state);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    (void)state; (void)size;
    ENTER("fmi2SerializedFMUstateSize", ANY);
    return fail(m, "fmi2SerializedFMUstateSize", "the model cannot serialize its state");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    (void)state; (void)bytes; (void)size;
    ENTER("fmi2SerializeFMUstate", ANY);
    return fail(m, "fmi2SerializeFMUstate", "the model cannot serialize its state");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    (void)bytes; (void)size; (void)state;
    ENTER("fmi2DeSerializeFMUstate", ANY);
    return fail(m, "fmi2DeSerializeFMUstate", "the model cannot serialize its state");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                        fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    ENTER("fmi2GetDirectionalDerivative", ANY);
    return fail(m, "fmi2GetDirectionalDerivative", "not provided");
}

fmi2Status fmi2EnterEventMode(fmi2Component comp) {
    ENTER("fmi2EnterEventMode", CONTINUOUS);
    m->mode = EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *info) {
    ENTER("fmi2NewDiscreteStates", EVENT);
    int values_changed = update_discrete_states(m);
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = m->terminate ? fmi2True : fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = values_changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = isfinite(m->next_event) ? fmi2True : fmi2False;
    info->nextEventTime = isfinite(m->next_event) ? m->next_event : 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp) {
    ENTER("fmi2EnterContinuousTimeMode", EVENT);
    m->mode = CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean no_prior, fmi2Boolean *enter_event,
                                       fmi2Boolean *terminate) {
    (void)no_prior;
    ENTER("fmi2CompletedIntegratorStep", CONTINUOUS);
    *enter_event = fmi2False;
    *terminate = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time) {
    ENTER("fmi2SetTime", EVENT | CONTINUOUS);
    set_time(m, time);
    return fmi2OK;
}

/* the continuous-time calls: the core's work, its problem (if any) as the error's message */
#define THROUGH_CORE(function, allowed, work)            \
    ENTER(#function, allowed);                           \
    const char *problem = work;                          \
    return problem ? fail(m, #function, problem) : fmi2OK

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t nx) {
    THROUGH_CORE(fmi2SetContinuousStates, CONTINUOUS, set_states(m, x, nx));
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real dx[], size_t nx) {
    THROUGH_CORE(fmi2GetDerivatives, RUNNING | TERMINATED | FAILED, get_derivatives(m, dx, nx));
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real z[], size_t nz) {
    THROUGH_CORE(fmi2GetEventIndicators, RUNNING | TERMINATED | FAILED, get_indicators(m, z, nz));
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx) {
    THROUGH_CORE(fmi2GetContinuousStates, RUNNING | TERMINATED | FAILED, get_states(m, x, nx));
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx) {
    ENTER("fmi2GetNominalsOfContinuousStates", RUNNING | TERMINATED | FAILED);
    for (size_t i = 0; i < nx; i++) x[i] = 1.0;
    return fmi2OK;
}
