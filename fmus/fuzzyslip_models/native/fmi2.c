/*
 * FMI 2.0 co-simulation API of the native twins (see component.h). Every status is
 * explicit: a bad value reference, a type mismatch or an invalid parameter is fmi2Error
 * with a message naming it; the instance stays usable for fmi2FreeInstance.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "component.h"

void log_error(Instance *c, const char *fmt, ...) {
    char buf[1024];
    va_list args;
    va_start(args, fmt);
    vsnprintf(buf, sizeof buf, fmt, args);
    va_end(args);
    if (c->cb.logger) c->cb.logger(c->cb.componentEnvironment, c->name, fmi2Error, "logStatusError", "%s", buf);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || guid == NULL || strcmp(guid, GUID) != 0) {
        if (cb && cb->logger)
            cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                       "%s: co-simulation only, and the GUID must be %s", MODEL_IDENTIFIER, GUID);
        return NULL;
    }
    Instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    if (cb) c->cb = *cb;
    snprintf(c->name, sizeof c->name, "%s", name ? name : MODEL_IDENTIFIER);
    start_values(c);
    return c;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ((Instance *)comp)->v.start_time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    Instance *c = comp;
    memset(&c->v.state, 0, sizeof c->v.state);
    if (!configure_parameters(c)) return fmi2Error;
    model_start(c, c->v.start_time);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    Instance *c = comp;
    if (!c->v.configured && !configure_parameters(c)) return fmi2Error;
    model_after_exchange(c);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    (void)no_set_prior;
    Instance *c = comp;
    if (!c->v.configured && !configure_parameters(c)) return fmi2Error; /* a tunable parameter changed */
    return model_step(c, t, h) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

/* fmi2Get/SetReal and fmi2Get/SetInteger: the same checks on different arrays */
#define NUMERIC_ACCESS(Type, array, is_type)                                                              \
    fmi2Status fmi2Get##Type(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2##Type v[]) { \
        Instance *c = comp;                                                                                 \
        for (size_t i = 0; i < n; i++) {                                                                    \
            if (!valid_reference(c, vr[i], is_type, #Type, 0)) return fmi2Error;                                      \
            v[i] = c->v.array[vr[i]];                                                                       \
        }                                                                                                   \
        return fmi2OK;                                                                                      \
    }                                                                                                       \
    fmi2Status fmi2Set##Type(fmi2Component comp, const fmi2ValueReference vr[], size_t n,                   \
                             const fmi2##Type v[]) {                                                        \
        Instance *c = comp;                                                                                 \
        for (size_t i = 0; i < n; i++) {                                                                    \
            if (!valid_reference(c, vr[i], is_type, #Type, 1)) return fmi2Error;                                      \
            c->v.array[vr[i]] = v[i];                                                                       \
            changed(c, vr[i]);                                                                              \
        }                                                                                                   \
        return fmi2OK;                                                                                      \
    }

NUMERIC_ACCESS(Real, real, IS_REAL)
NUMERIC_ACCESS(Integer, integer, IS_INTEGER)

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    Instance *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (!valid_reference(c, vr[i], IS_BOOLEAN, "Boolean", 0)) return fmi2Error;
        v[i] = c->v.boolean[vr[i]] ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    Instance *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (!valid_reference(c, vr[i], IS_BOOLEAN, "Boolean", 1)) return fmi2Error;
        c->v.boolean[vr[i]] = v[i] != fmi2False;
        changed(c, vr[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Instance *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (!valid_reference(c, vr[i], IS_STRING, "String", 0)) return fmi2Error;
        v[i] = c->v.string[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    Instance *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (!valid_reference(c, vr[i], IS_STRING, "String", 1) || !set_string(c, vr[i], v[i])) return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    Values *copy = copy_state(comp, *state);
    if (!copy) return fmi2Error;
    *state = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    return restore_state(comp, state) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    free(*state);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)c; (void)s;
    *size = serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    return serialize(comp, s, (unsigned char *)b, n) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    Values *copy = deserialize(comp, (const unsigned char *)b, n);
    if (!copy) return fmi2Error;
    *s = copy;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v;
    return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v;
    return fmi2Error;
}
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
