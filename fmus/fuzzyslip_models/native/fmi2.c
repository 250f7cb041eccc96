/*
 * FMI 2.0 API of the native twins (see component.h): co-simulation, and Model Exchange for a
 * model with continuous states (MODEL_STATES; NativePlant). Every status is explicit: a call in a state that does not allow it, a bad value reference, a type
 * mismatch, an invalid parameter, a non-finite input or a step that does not start at the
 * instance's time is fmi2Error with a message naming it, and leaves the instance in the
 * error state (getters, FMU states, fmi2Reset and fmi2FreeInstance still work).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "component.h"

/* An error status: logged by the check that failed; the instance is in the error state. */
static fmi2Status error(Instance *c) {
    c->v.mode = MODE_ERROR;
    return fmi2Error;
}

/* Each function's allowed modes (FMI 2.0 sections 3.2.3 and 4.2.4; our twins have no step in
 * progress) */
#define M_ANY MODE_ANY
#define M_GET (MODE_INITIALIZATION | MODE_RUNNING | MODE_TERMINATED | MODE_ERROR)
#define M_SET (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_RUNNING)
#define ENTER(function, allowed)                                   \
    Instance *c = comp;                                            \
    if (c == NULL) return fmi2Error;                               \
    if (!in_mode(c, function, allowed)) return error(c)

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)resources; (void)visible; (void)logging;
#ifdef MODEL_STATES
    int offered = type == fmi2CoSimulation || type == fmi2ModelExchange;
#define INTERFACES "co-simulation or Model Exchange"
#else
    int offered = type == fmi2CoSimulation;
#define INTERFACES "co-simulation only"
#endif
    if (!offered || guid == NULL || strcmp(guid, GUID) != 0) {
        if (cb && cb->logger)
            cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                       "%s: " INTERFACES ", and the GUID must be %s", MODEL_IDENTIFIER, GUID);
        return NULL;
    }
    Instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    if (cb) c->cb = *cb;
    snprintf(c->name, sizeof c->name, "%s", name ? name : MODEL_IDENTIFIER);
    c->v.model_exchange = type == fmi2ModelExchange;
    reset_instance(c);
#ifdef MODEL_ENGINE
    if (!model_instantiate(c)) {
        free(c);
        return NULL;
    }
#endif
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
#ifdef MODEL_ENGINE
    if (comp != NULL) model_free((Instance *)comp);
#endif
    free(comp);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)on; (void)n; (void)cats;
    ENTER("fmi2SetDebugLogging", M_ANY);
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ENTER("fmi2SetupExperiment", MODE_INSTANTIATED);
    c->v.start_time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    ENTER("fmi2EnterInitializationMode", MODE_INSTANTIATED);
    memset(&c->v.state, 0, sizeof c->v.state);
    if (!configure_parameters(c)) return error(c);
    model_start(c, c->v.start_time);
    c->v.time = c->v.start_time;
    c->v.mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    ENTER("fmi2ExitInitializationMode", MODE_INITIALIZATION);
    if (!c->v.configured && !configure_parameters(c)) return error(c);
    model_after_exchange(c);
    c->v.mode = c->v.model_exchange ? MODE_EVENT : MODE_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    ENTER("fmi2Terminate", MODE_RUNNING);
    c->v.mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    ENTER("fmi2Reset", M_ANY);
    reset_instance(c);
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    (void)no_set_prior;
    ENTER("fmi2DoStep", MODE_STEP);
    if (!valid_step(c, "fmi2DoStep", t, h)) return error(c);
    if (!c->v.configured && !configure_parameters(c)) return error(c); /* a tunable parameter changed */
    if (!model_step(c, t, h)) return error(c);
    c->v.time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    ENTER("fmi2CancelStep", 0); /* a step is never in progress: fmi2DoStep returns when it is done */
    return fmi2OK;
}

/* fmi2Get/SetReal and fmi2Get/SetInteger: the same checks on different arrays (a Real input
 * must also be finite; a Model Exchange model's derivatives are Reals too) */
#ifdef MODEL_STATES
#define GET_DERIVATIVE                                                                                      \
    if (IS_DERIVATIVE(vr[i])) {                                                                             \
        if (!derivative_value(c, "fmi2GetReal", vr[i], &v[i])) return error(c);                            \
        continue;                                                                                           \
    }
#else
#define GET_DERIVATIVE
#endif
#define NUMERIC_ACCESS(Type, array, is_type, check_value, special_get)                                     \
    fmi2Status fmi2Get##Type(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2##Type v[]) { \
        ENTER("fmi2Get" #Type, M_GET);                                                                     \
        for (size_t i = 0; i < n; i++) {                                                                    \
            special_get                                                                                     \
            if (!valid_reference(c, vr[i], is_type, #Type, 0)) return error(c);                             \
            v[i] = c->v.array[vr[i]];                                                                       \
        }                                                                                                   \
        return fmi2OK;                                                                                      \
    }                                                                                                       \
    fmi2Status fmi2Set##Type(fmi2Component comp, const fmi2ValueReference vr[], size_t n,                   \
                             const fmi2##Type v[]) {                                                        \
        ENTER("fmi2Set" #Type, M_SET);                                                                     \
        for (size_t i = 0; i < n; i++) {                                                                    \
            if (!valid_reference(c, vr[i], is_type, #Type, 1) || !settable(c, "fmi2Set" #Type, vr[i]) ||     \
                !(check_value))                                                                             \
                return error(c);                                                                            \
            c->v.array[vr[i]] = v[i];                                                                       \
            changed(c, vr[i]);                                                                              \
        }                                                                                                   \
        return fmi2OK;                                                                                      \
    }

NUMERIC_ACCESS(Real, real, IS_REAL, finite_input(c, "fmi2SetReal", vr[i], v[i]), GET_DERIVATIVE)
NUMERIC_ACCESS(Integer, integer, IS_INTEGER, 1, )

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    ENTER("fmi2GetBoolean", M_GET);
    for (size_t i = 0; i < n; i++) {
        if (!valid_reference(c, vr[i], IS_BOOLEAN, "Boolean", 0)) return error(c);
        v[i] = c->v.boolean[vr[i]] ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    ENTER("fmi2SetBoolean", M_SET);
    for (size_t i = 0; i < n; i++) {
        if (!valid_reference(c, vr[i], IS_BOOLEAN, "Boolean", 1) || !settable(c, "fmi2SetBoolean", vr[i]))
            return error(c);
        c->v.boolean[vr[i]] = v[i] != fmi2False;
        changed(c, vr[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    ENTER("fmi2GetString", M_GET);
    for (size_t i = 0; i < n; i++) {
        if (!valid_reference(c, vr[i], IS_STRING, "String", 0)) return error(c);
        v[i] = c->v.string[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    ENTER("fmi2SetString", M_SET);
    for (size_t i = 0; i < n; i++) {
        if (!valid_reference(c, vr[i], IS_STRING, "String", 1) || !settable(c, "fmi2SetString", vr[i]) ||
            !set_string(c, vr[i], v[i]))
            return error(c);
    }
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    ENTER("fmi2GetFMUstate", M_ANY);
    Values *copy = copy_state(c, *state);
    if (!copy) return error(c);
    *state = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    ENTER("fmi2SetFMUstate", M_ANY);
    return restore_state(c, state) ? fmi2OK : error(c);
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    ENTER("fmi2FreeFMUstate", M_ANY);
    free(*state);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate s, size_t *size) {
    (void)s;
    ENTER("fmi2SerializedFMUstateSize", M_ANY);
    *size = serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    ENTER("fmi2SerializeFMUstate", M_ANY);
    return serialize(c, s, (unsigned char *)b, n) ? fmi2OK : error(c);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    ENTER("fmi2DeSerializeFMUstate", M_ANY);
    Values *copy = deserialize(c, (const unsigned char *)b, n);
    if (!copy) return error(c);
    *s = copy;
    return fmi2OK;
}

/* Derivatives: the modelDescription offers none (providesDirectionalDerivative and
 * canInterpolateInputs are false, maxOutputDerivativeOrder is 0). */
static fmi2Status not_offered(fmi2Component comp, const char *function) {
    ENTER(function, M_ANY);
    log_error(c, "%s is not offered by %s (see its modelDescription's capability flags)", function, MODEL_IDENTIFIER);
    return error(c);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return not_offered(c, "fmi2GetDirectionalDerivative");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v;
    return not_offered(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v;
    return not_offered(c, "fmi2GetRealOutputDerivatives");
}
/* The step status queries: the last successful time, and that the slave does not ask to end
 * the simulation; a step is never pending, so every other status is discard (FMI 2.0 section
 * 4.2.3: a status the slave cannot provide). */
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind k, fmi2Real *v) {
    ENTER("fmi2GetRealStatus", MODE_STEP | MODE_TERMINATED);
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = c->v.time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind k, fmi2Boolean *v) {
    ENTER("fmi2GetBooleanStatus", MODE_STEP | MODE_TERMINATED);
    if (k != fmi2Terminated) return fmi2Discard;
    *v = fmi2False; /* a twin never asks to end the simulation */
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { (void)c; (void)k; (void)v; return fmi2Discard; }

#ifdef MODEL_STATES
/* Model Exchange (FMI 2.0 section 3.2): no event indicators, no time events; the host
 * integrates the states over continuous-time mode. */
fmi2Status fmi2EnterEventMode(fmi2Component comp) {
    ENTER("fmi2EnterEventMode", MODE_CONTINUOUS);
    c->v.mode = MODE_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *info) {
    ENTER("fmi2NewDiscreteStates", MODE_EVENT);
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp) {
    ENTER("fmi2EnterContinuousTimeMode", MODE_EVENT);
    c->v.mode = MODE_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean no_set_prior, fmi2Boolean *enter_event,
                                       fmi2Boolean *terminate) {
    (void)no_set_prior;
    ENTER("fmi2CompletedIntegratorStep", MODE_CONTINUOUS);
    *enter_event = fmi2False;
    *terminate = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real t) {
    ENTER("fmi2SetTime", MODE_EVENT | MODE_CONTINUOUS);
    c->v.time = t;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t n) {
    ENTER("fmi2SetContinuousStates", MODE_CONTINUOUS);
    return set_states(c, "fmi2SetContinuousStates", x, n) ? fmi2OK : error(c);
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real dx[], size_t n) {
    ENTER("fmi2GetDerivatives", M_GET);
    return derivatives_of(c, "fmi2GetDerivatives", dx, n) ? fmi2OK : error(c);
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real z[], size_t n) {
    (void)z;
    ENTER("fmi2GetEventIndicators", M_GET);
    if (n == 0) return fmi2OK;
    log_error(c, "fmi2GetEventIndicators: %zu indicators asked for, %s has none", n, MODEL_IDENTIFIER);
    return error(c);
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t n) {
    ENTER("fmi2GetContinuousStates", M_GET);
    return states_of(c, "fmi2GetContinuousStates", x, n) ? fmi2OK : error(c);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real nominals[], size_t n) {
    ENTER("fmi2GetNominalsOfContinuousStates", M_GET);
    for (size_t i = 0; i < n; i++) nominals[i] = 1.0;
    return fmi2OK;
}
#endif
