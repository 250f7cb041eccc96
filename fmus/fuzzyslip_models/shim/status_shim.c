/*
 * status_shim: the FMI 2.0 library of our pythonfmu FMUs. It forwards every call to
 * pythonfmu's export library (shipped beside it as pythonfmu_export.so) and fixes two
 * things. First, pythonfmu 0.7 reports every Python exception as fmi2Fatal, also an invalid
 * parameter, a plant step that cannot meet its tolerance or a call the standard does not
 * allow. When the FMU's own message names one of those (ParameterError, ToleranceError,
 * UsageError: fuzzyslip_models/fmi_usage.py), the shim returns fmi2Error, as FMI 2.0 asks
 * for an error the model itself diagnosed (the instance is not corrupted), and from then on
 * answers every call of that instance but fmi2Reset with fmi2Error without forwarding
 * (pythonfmu has already released the instance's Python objects, so forwarding could crash).
 * fmi2FreeInstance frees the shim's part only, for the same reason.
 *
 * Second, pythonfmu 0.7's fmi2Reset answers fmi2OK and resets nothing (it calls no method of
 * the slave). The shim implements it as the standard means it: the instance returns to its
 * state right after fmi2Instantiate, by freeing pythonfmu's instance (unless an error had
 * released it already) and instantiating a new one with the same arguments, behind the same
 * fmi2Component.
 *
 * It also fixes pythonfmu 0.7's teardown at process exit. pythonfmu keeps its interpreter
 * state in a namespace-scope std::shared_ptr, whose destructor exit() runs among the atexit
 * handlers; its library destructor (finalizePythonInterpreter, from .fini_array) runs after
 * them, in _dl_fini, and assigns nullptr to the already destroyed shared_ptr: it decrements
 * the freed control block again (valgrind: invalid read in finalizePythonInterpreter of a
 * block freed in __run_exit_handlers), which corrupts the heap and aborts some hosts. The
 * shim registers an atexit handler right after loading pythonfmu's library, so that it runs
 * before that destructor (handlers run in reverse order), and calls finalizePythonInterpreter
 * there, while the shared_ptr is alive: the state is released once, in order, and the later
 * calls find an empty pointer. The shim is linked with -z nodelete (pythonfmu's library is
 * never unloaded either, it has STB_GNU_UNIQUE symbols), so the handler runs at process exit
 * only, never at a host's dlclose: a host may unload and reload the FMU and keep one
 * interpreter.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <libgen.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions host;
    fmi2CallbackFunctions forwarded;
    char last_message[2048];
    int poisoned;
    /* the fmi2Instantiate arguments, for fmi2Reset */
    char *name, *guid, *resources;
    fmi2Type type;
    fmi2Boolean visible, logging;
} Shim;

static void *library = NULL;
static char load_error[4400] = "";

typedef void release_function(void);

/* At process exit, before pythonfmu's static destructors (see the comment at the top). */
static void release_python_state(void) {
    release_function *release = (release_function *)dlsym(library, "finalizePythonInterpreter");
    if (release != NULL) release();
}

static void *inner_symbol(const char *name) {
    if (library == NULL) {
        Dl_info info;
        if (!dladdr((void *)&inner_symbol, &info)) {
            snprintf(load_error, sizeof load_error, "cannot find the path of the FMU library");
            return NULL;
        }
        char path[4096];
        snprintf(path, sizeof path, "%s", info.dli_fname);
        char target[4200];
        snprintf(target, sizeof target, "%s/pythonfmu_export.so", dirname(path));
        library = dlopen(target, RTLD_NOW | RTLD_LOCAL);
        if (library == NULL) {
            const char *reason = dlerror(); /* once: a second call returns NULL */
            snprintf(load_error, sizeof load_error, "%s", reason ? reason : "unknown error");
            return NULL;
        }
        atexit(release_python_state);
    }
    return dlsym(library, name);
}

#define INNER(name) ((name##TYPE *)inner_symbol(#name))

static void shim_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                        fmi2String category, fmi2String message, ...) {
    Shim *s = (Shim *)env;
    va_list args;
    va_start(args, message);
    vsnprintf(s->last_message, sizeof s->last_message, message, args);
    va_end(args);
    if (s->host.logger) s->host.logger(s->host.componentEnvironment, instance, status, category, "%s", s->last_message);
}

/* fmi2Fatal caused by a ParameterError, a ToleranceError or a UsageError becomes fmi2Error and
 * poisons the instance. */
static fmi2Status map(Shim *s, fmi2Status status) {
    if (status == fmi2Fatal && (strstr(s->last_message, "ParameterError") != NULL ||
                                strstr(s->last_message, "ToleranceError") != NULL ||
                                strstr(s->last_message, "UsageError") != NULL)) {
        s->poisoned = 1;
        return fmi2Error;
    }
    return status;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *callbacks, fmi2Boolean visible, fmi2Boolean logging) {
    fmi2InstantiateTYPE *instantiate = INNER(fmi2Instantiate);
    if (instantiate == NULL) {
        if (callbacks && callbacks->logger)
            callbacks->logger(callbacks->componentEnvironment, name, fmi2Fatal, "logStatusFatal",
                              "cannot load pythonfmu_export.so beside the FMU library: %s (a non-Python host "
                              "needs this Python's environment: see `fuzzyslip host-env`)", load_error);
        return NULL;
    }
    Shim *s = calloc(1, sizeof *s);
    if (s == NULL) return NULL;
    s->host = *callbacks;
    s->forwarded = *callbacks;
    s->forwarded.logger = shim_logger;
    s->forwarded.componentEnvironment = s;
    s->name = strdup(name ? name : "");
    s->guid = strdup(guid ? guid : "");
    s->resources = strdup(resources ? resources : "");
    s->type = type;
    s->visible = visible;
    s->logging = logging;
    if (s->name != NULL && s->guid != NULL && s->resources != NULL)
        s->inner = instantiate(name, type, guid, resources, &s->forwarded, visible, logging);
    if (s->inner == NULL) {
        free(s->name); free(s->guid); free(s->resources); free(s);
        return NULL;
    }
    return s;
}

void fmi2FreeInstance(fmi2Component c) {
    Shim *s = c;
    if (s == NULL) return;
    if (!s->poisoned) INNER(fmi2FreeInstance)(s->inner);
    free(s->name); free(s->guid); free(s->resources);
    free(s);
}

fmi2Status fmi2Reset(fmi2Component c) {
    Shim *s = c;
    if (!s->poisoned) INNER(fmi2FreeInstance)(s->inner);
    s->inner = INNER(fmi2Instantiate)(s->name, s->type, s->guid, s->resources, &s->forwarded, s->visible,
                                     s->logging);
    s->poisoned = s->inner == NULL; /* a failed instantiation was logged; only fmi2FreeInstance is left */
    return s->inner == NULL ? fmi2Error : fmi2OK;
}

#define FORWARD(name, params, args)                          \
    fmi2Status name params {                                 \
        Shim *s = c;                                         \
        if (s->poisoned) return fmi2Error;                   \
        return map(s, INNER(name) args);                     \
    }

FORWARD(fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]),
        (s->inner, on, n, cats))
FORWARD(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real start, fmi2Boolean sd,
                              fmi2Real stop), (s->inner, td, tol, start, sd, stop))
FORWARD(fmi2EnterInitializationMode, (fmi2Component c), (s->inner))
FORWARD(fmi2ExitInitializationMode, (fmi2Component c), (s->inner))
FORWARD(fmi2Terminate, (fmi2Component c), (s->inner))
FORWARD(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]), (s->inner, vr, n, v))
FORWARD(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *state), (s->inner, state))
FORWARD(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate state), (s->inner, state))
FORWARD(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *state), (s->inner, state))
FORWARD(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate state, size_t *size), (s->inner, state, size))
FORWARD(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate state, fmi2Byte b[], size_t n),
        (s->inner, state, b, n))
FORWARD(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *state),
        (s->inner, b, n, state))
FORWARD(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                       const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]),
        (s->inner, u, nu, z, nz, dv, dz))
FORWARD(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Integer order[], const fmi2Real v[]), (s->inner, vr, n, order, v))
FORWARD(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], fmi2Real v[]), (s->inner, vr, n, order, v))
FORWARD(fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior), (s->inner, t, h, no_prior))
FORWARD(fmi2CancelStep, (fmi2Component c), (s->inner))
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (s->inner, k, v))
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (s->inner, k, v))
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (s->inner, k, v))
FORWARD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), (s->inner, k, v))
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (s->inner, k, v))
