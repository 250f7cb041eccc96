/*
 * The FMI 3.0 co-simulation skeleton of the engine's typed test models (fuzzyslip.models.typed_fmus):
 * variables of every FMI 3.0 type, scalars and arrays, from a generated table (typed_model.h:
 * per variable its value reference, the store array it lives in, its offset and element count,
 * its causality; the start values; the model's `model_step` and `model_outputs`). Every
 * accessor copies the elements of each value reference in turn (FMI 3.0 section 2.2.6.1:
 * arrays are serialized row-major); Enumerations live in the Int64 store. The state machine
 * is the standard's (section 4.2.4, without event mode): a call the mode does not allow, a
 * wrong value reference or count, a variable that cannot be set now is fmi3Error with a message
 * and leaves the instance in the error mode. Structural parameters are fixed here: this FMU
 * has no configuration mode.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "typed_model.h"

enum { INSTANTIATED = 1, INITIALIZATION = 2, STEP = 4, TERMINATED = 8, FAILED = 16 };
#define ANY (INSTANTIATED | INITIALIZATION | STEP | TERMINATED | FAILED)

typedef struct {
    Values v;
    double time;
    long steps; /* completed steps */
    int mode;
} State;

typedef struct {
    State s;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    char name[128];
} Instance;

static fmi3Status fail(Instance *c, const char *function, const char *detail) {
    if (c->log) {
        char text[512];
        snprintf(text, sizeof text, "%s: %s", function, detail);
        c->log(c->env, fmi3Error, "logStatusError", text);
    }
    c->s.mode = FAILED;
    return fmi3Error;
}

static const char *mode_name(int mode) {
    static const char *names[] = {"instantiated", "initialization", "step", "terminated", "error"};
    int i = 0;
    while (mode > 1) { mode >>= 1; i++; }
    return names[i];
}

#define ENTER(function, allowed)                                                   \
    Instance *c = comp;                                                            \
    if (c == NULL) return fmi3Error;                                               \
    if (!(c->s.mode & (allowed))) return fail(c, function, mode_name(c->s.mode))

static fmi3Status not_offered(fmi3Instance comp, const char *function) {
    ENTER(function, ANY);
    return fail(c, function, "not offered by " MODEL_IDENTIFIER " (a co-simulation FMU without clocks or event mode)");
}

static void start_values(Instance *c) {
    c->s.v = START;
    c->s.time = 0.0;
    c->s.steps = 0;
    c->s.mode = INSTANTIATED;
}

static const Variable *variable(fmi3ValueReference vr) {
    for (size_t i = 0; i < N_VARIABLES; i++)
        if (VARIABLES[i].vr == vr) return &VARIABLES[i];
    return NULL;
}

/* The variable behind `vr` if it is of store `store` (and may be set now, when `writing`), else
 * NULL after failing with why. */
static const Variable *checked(Instance *c, const char *function, fmi3ValueReference vr, int store, int writing) {
    char text[160];
    const Variable *var = variable(vr);
    if (var == NULL || var->store != store) {
        snprintf(text, sizeof text, "value reference %u is no variable of this type", (unsigned)vr);
        fail(c, function, text);
        return NULL;
    }
    if (!writing) return var;
    const char *why = NULL;
    if (var->causality == CAUSALITY_INPUT) why = NULL;
    else if (var->causality == CAUSALITY_PARAMETER) {
        if (!var->tunable && !(c->s.mode & (INSTANTIATED | INITIALIZATION)))
            why = "is a fixed parameter: it cannot change after initialization";
    } else why = var->causality == CAUSALITY_STRUCTURAL ? "is a structural parameter (no configuration mode here)"
                                                       : "is not an input or a parameter";
    if (why) {
        snprintf(text, sizeof text, "'%s' %s", var->name, why);
        fail(c, function, text);
        return NULL;
    }
    return var;
}

/* The number of values the value references hold together. */
static size_t elements(const fmi3ValueReference vr[], size_t n) {
    size_t total = 0;
    for (size_t i = 0; i < n; i++) {
        const Variable *var = variable(vr[i]);
        total += var ? var->count : 1;
    }
    return total;
}

static fmi3Status wrong_count(Instance *c, const char *function, size_t given, size_t held) {
    char text[160];
    snprintf(text, sizeof text, "%zu values given for value references that hold %zu", given, held);
    return fail(c, function, text);
}

#define NUMERIC_ACCESS(Type, ctype)                                                                               \
    fmi3Status fmi3Get##Type(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, ctype v[], size_t nv) {  \
        ENTER("fmi3Get" #Type, ANY);                                                                             \
        if (nv != elements(vr, n)) return wrong_count(c, "fmi3Get" #Type, nv, elements(vr, n));                   \
        size_t k = 0;                                                                                             \
        for (size_t i = 0; i < n; i++) {                                                                          \
            const Variable *var = checked(c, "fmi3Get" #Type, vr[i], STORE_##Type, 0);                            \
            if (!var) return fmi3Error;                                                                           \
            if (var->vr == VR_TIME) c->s.v.Float64[var->offset] = c->s.time;                                      \
            memcpy(&v[k], &c->s.v.Type[var->offset], var->count * sizeof(ctype));                                \
            k += var->count;                                                                                      \
        }                                                                                                         \
        return fmi3OK;                                                                                            \
    }                                                                                                             \
    fmi3Status fmi3Set##Type(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, const ctype v[],         \
                             size_t nv) {                                                                         \
        ENTER("fmi3Set" #Type, INSTANTIATED | INITIALIZATION | STEP);                                            \
        if (nv != elements(vr, n)) return wrong_count(c, "fmi3Set" #Type, nv, elements(vr, n));                   \
        size_t k = 0;                                                                                             \
        for (size_t i = 0; i < n; i++) {                                                                          \
            const Variable *var = checked(c, "fmi3Set" #Type, vr[i], STORE_##Type, 1);                            \
            if (!var) return fmi3Error;                                                                           \
            memcpy(&c->s.v.Type[var->offset], &v[k], var->count * sizeof(ctype));                                 \
            k += var->count;                                                                                      \
        }                                                                                                         \
        return fmi3OK;                                                                                            \
    }

NUMERIC_ACCESS(Float32, fmi3Float32)
NUMERIC_ACCESS(Float64, fmi3Float64)
NUMERIC_ACCESS(Int8, fmi3Int8)
NUMERIC_ACCESS(UInt8, fmi3UInt8)
NUMERIC_ACCESS(Int16, fmi3Int16)
NUMERIC_ACCESS(UInt16, fmi3UInt16)
NUMERIC_ACCESS(Int32, fmi3Int32)
NUMERIC_ACCESS(UInt32, fmi3UInt32)
NUMERIC_ACCESS(Int64, fmi3Int64)
NUMERIC_ACCESS(UInt64, fmi3UInt64)
NUMERIC_ACCESS(Boolean, fmi3Boolean)

fmi3Status fmi3GetString(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, fmi3String v[], size_t nv) {
    ENTER("fmi3GetString", ANY);
    if (nv != elements(vr, n)) return wrong_count(c, "fmi3GetString", nv, elements(vr, n));
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        const Variable *var = checked(c, "fmi3GetString", vr[i], STORE_String, 0);
        if (!var) return fmi3Error;
        for (size_t j = 0; j < var->count; j++) v[k++] = c->s.v.String[var->offset + j];
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, const fmi3String v[],
                         size_t nv) {
    ENTER("fmi3SetString", INSTANTIATED | INITIALIZATION | STEP);
    if (nv != elements(vr, n)) return wrong_count(c, "fmi3SetString", nv, elements(vr, n));
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        const Variable *var = checked(c, "fmi3SetString", vr[i], STORE_String, 1);
        if (!var) return fmi3Error;
        for (size_t j = 0; j < var->count; j++, k++) {
            if (v[k] == NULL || strlen(v[k]) >= STRING_SIZE) return fail(c, "fmi3SetString", "NULL or too long a string");
            snprintf(c->s.v.String[var->offset + j], STRING_SIZE, "%s", v[k]);
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetBinary(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, size_t sizes[], fmi3Binary v[],
                         size_t nv) {
    ENTER("fmi3GetBinary", ANY);
    if (nv != elements(vr, n)) return wrong_count(c, "fmi3GetBinary", nv, elements(vr, n));
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        const Variable *var = checked(c, "fmi3GetBinary", vr[i], STORE_Binary, 0);
        if (!var) return fmi3Error;
        for (size_t j = 0; j < var->count; j++, k++) {
            v[k] = c->s.v.Binary[var->offset + j];
            sizes[k] = c->s.v.BinarySize[var->offset + j];
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance comp, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                         const fmi3Binary v[], size_t nv) {
    ENTER("fmi3SetBinary", INSTANTIATED | INITIALIZATION | STEP);
    if (nv != elements(vr, n)) return wrong_count(c, "fmi3SetBinary", nv, elements(vr, n));
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        const Variable *var = checked(c, "fmi3SetBinary", vr[i], STORE_Binary, 1);
        if (!var) return fmi3Error;
        for (size_t j = 0; j < var->count; j++, k++) {
            if (sizes[k] > BINARY_SIZE || (sizes[k] && v[k] == NULL))
                return fail(c, "fmi3SetBinary", "NULL or too long a binary");
            memcpy(c->s.v.Binary[var->offset + j], v[k], sizes[k]);
            c->s.v.BinarySize[var->offset + j] = sizes[k];
        }
    }
    return fmi3OK;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance comp, fmi3Boolean on, size_t n, const fmi3String categories[]) {
    (void)on; (void)n; (void)categories;
    ENTER("fmi3SetDebugLogging", ANY);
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
    c->env = environment;
    c->log = log;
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

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance comp, fmi3Boolean tolerance_defined, fmi3Float64 tolerance,
                                       fmi3Float64 start, fmi3Boolean stop_defined, fmi3Float64 stop) {
    (void)tolerance_defined; (void)tolerance; (void)stop_defined; (void)stop;
    ENTER("fmi3EnterInitializationMode", INSTANTIATED);
    c->s.time = start;
    model_outputs(&c->s.v, c->s.steps);
    c->s.mode = INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance comp) {
    ENTER("fmi3ExitInitializationMode", INITIALIZATION);
    model_outputs(&c->s.v, c->s.steps); /* the inputs exchanged during initialization */
    c->s.mode = STEP;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c) { return not_offered(c, "fmi3EnterEventMode"); }
fmi3Status fmi3EnterStepMode(fmi3Instance c) { return not_offered(c, "fmi3EnterStepMode"); }

fmi3Status fmi3Terminate(fmi3Instance comp) {
    ENTER("fmi3Terminate", STEP);
    c->s.mode = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance comp) {
    ENTER("fmi3Reset", ANY);
    start_values(c);
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance comp, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_prior,
                      fmi3Boolean *event_handling_needed, fmi3Boolean *terminate, fmi3Boolean *early_return,
                      fmi3Float64 *last_successful_time) {
    (void)no_set_prior;
    ENTER("fmi3DoStep", STEP);
    *event_handling_needed = fmi3False;
    *terminate = fmi3False;
    *early_return = fmi3False;
    *last_successful_time = c->s.time;
    if (!(h > 0.0) || fabs(t - c->s.time) > 1e-12 * fmax(1.0, fabs(t)))
        return fail(c, "fmi3DoStep", "the step must start at the instance's time and have h > 0");
    model_step(&c->s.v, t, h);
    c->s.steps++;
    model_outputs(&c->s.v, c->s.steps);
    *last_successful_time = c->s.time = t + h;
    return fmi3OK;
}

fmi3Status fmi3GetFMUState(fmi3Instance comp, fmi3FMUState *state) {
    ENTER("fmi3GetFMUState", ANY);
    State *copy = *state ? (State *)*state : malloc(sizeof *copy);
    if (!copy) return fail(c, "fmi3GetFMUState", "out of memory");
    *copy = c->s;
    *state = copy;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance comp, fmi3FMUState state) {
    ENTER("fmi3SetFMUState", ANY);
    if (!state) return fail(c, "fmi3SetFMUState", "no state given");
    c->s = *(State *)state;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance comp, fmi3FMUState *state) {
    ENTER("fmi3FreeFMUState", ANY);
    free(*state);
    *state = NULL;
    return fmi3OK;
}


#define FMI3_OFFERS_BINARY
#define FMI3_ONLY_INTERFACE "co-simulation only" /* how fmi3_not_offered.h refuses scheduled execution */
#include "fmi3_not_offered.h"
