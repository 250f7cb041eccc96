/*
 * misuse_host: a host that misuses an FMU on purpose, one case per process, the way hosts we
 * do not control do (tests/test_misuse.py). It loads an FMU's library (FMI 2.0 or 3.0
 * co-simulation), makes the calls of one case and prints, one line each, every status
 * ("status FUNCTION CODE") and every log message ("log STATUS MESSAGE"); "value T VR V" lines
 * carry outputs for the reset case. Value references come from the caller (looked up by
 * name in the modelDescription by the test). After a fatal status it makes no further call,
 * fmiFreeInstance included, as the standard requires ("skipped FUNCTION" lines).
 *
 *   misuse_host LIBRARY VERSION(2|3) GUID RESOURCE_URI CASE [VR ...]
 *
 * Cases: step_before_initialization, zero_step, negative_step, step_from_the_past,
 * nan_input VR, infinite_input VR, fixed_parameter VR, call_after_error,
 * step_after_terminate, reset VR... (inputs set, 100 steps, inputs changed, 100 steps, the
 * outputs VR... printed; reset; the same again).
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi3Functions.h"

#define H 0.001
#define RESET_STEPS 200

static void *library;
static int version;
static void *instance;
static int fatal; /* a call answered fatal: no further calls */

static void *symbol(const char *name) {
    void *f = dlsym(library, name);
    if (f == NULL) {
        fprintf(stderr, "misuse_host: no symbol %s\n", name);
        exit(2);
    }
    return f;
}

static int report(const char *function, int status) {
    printf("status %s %d\n", function, status);
    fflush(stdout);
    fatal = fatal || status == 4; /* fmi2Fatal, fmi3Fatal */
    return status;
}

static int skipped(const char *function) {
    printf("skipped %s\n", function);
    return -1;
}

/* one line per message: pythonfmu's span several (the exception after its own words) */
static void print_log(int status, const char *message) {
    printf("log %d ", status);
    for (const char *c = message; *c; c++) putchar(*c == '\n' ? ' ' : *c);
    putchar('\n');
    fflush(stdout);
}

static void log_fmi2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                 fmi2String message, ...) {
    (void)env; (void)name; (void)category;
    char text[2048];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    print_log(status, text);
}

static void log_fmi3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env; (void)category;
    print_log(status, message);
}

static const fmi2CallbackFunctions callbacks2 = {log_fmi2, calloc, free, NULL, NULL};

#define CALL2(name, ...) (fatal ? skipped(#name) : report(#name, ((name##TYPE *)symbol(#name))(__VA_ARGS__)))
#define CALL3 CALL2

static void instantiate(const char *guid, const char *resources) {
    if (version == 2)
        instance = ((fmi2InstantiateTYPE *)symbol("fmi2Instantiate"))("misused", fmi2CoSimulation, guid, resources,
                                                                       &callbacks2, fmi2False, fmi2True);
    else
        instance = ((fmi3InstantiateCoSimulationTYPE *)symbol("fmi3InstantiateCoSimulation"))(
            "misused", guid, resources, fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0, NULL, log_fmi3, NULL);
    if (instance == NULL) {
        fprintf(stderr, "misuse_host: instantiation failed\n");
        exit(2);
    }
}

static void initialize(void) {
    if (version == 2) {
        CALL2(fmi2SetupExperiment, instance, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        CALL2(fmi2EnterInitializationMode, instance);
        CALL2(fmi2ExitInitializationMode, instance);
    } else {
        CALL3(fmi3EnterInitializationMode, instance, fmi3False, 0.0, 0.0, fmi3False, 0.0);
        CALL3(fmi3ExitInitializationMode, instance);
    }
}

static int step(double t, double h) {
    if (version == 2) return CALL2(fmi2DoStep, instance, t, h, fmi2True);
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    return CALL3(fmi3DoStep, instance, t, h, fmi3True, &event, &terminate, &early, &last);
}

static int set_real(unsigned vr, double value) {
    if (version == 2) return CALL2(fmi2SetReal, instance, &vr, 1, &value);
    return CALL3(fmi3SetFloat64, instance, &vr, 1, &value, 1);
}

static double get_real(unsigned vr) {
    double value = NAN;
    if (version == 2) CALL2(fmi2GetReal, instance, &vr, 1, &value);
    else CALL3(fmi3GetFloat64, instance, &vr, 1, &value, 1);
    return value;
}

/* the reset case's run: every input at 0.1, 0.2 ... before initialization, halfway at -0.3,
 * -0.6 ... (inputs: the VR arguments marked with a leading 'i') */
static void run_and_print(int argc, char **argv, int first) {
    for (int k = 0; k <= RESET_STEPS; k++) {
        if (k == 0 || k == RESET_STEPS / 2)
            for (int i = first, n = 1; i < argc; i++)
                if (argv[i][0] == 'i') set_real((unsigned)strtoul(argv[i] + 1, NULL, 10), (k ? -0.3 : 0.1) * n++);
        if (k == 0) {
            initialize();
            continue;
        }
        step((k - 1) * H, H);
        for (int i = first; i < argc; i++) {
            if (argv[i][0] == 'i') continue;
            unsigned vr = (unsigned)strtoul(argv[i], NULL, 10);
            printf("value %d %u %.17g\n", k, vr, get_real(vr));
        }
    }
}

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: misuse_host LIBRARY VERSION GUID RESOURCE_URI CASE [VR ...]\n");
        return 2;
    }
    library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        fprintf(stderr, "misuse_host: %s\n", dlerror());
        return 2;
    }
    version = atoi(argv[2]);
    const char *which = argv[5];
    unsigned vr = argc > 6 ? (unsigned)strtoul(argv[6], NULL, 10) : 0;
    instantiate(argv[3], argv[4]);
    if (!strcmp(which, "step_before_initialization")) {
        step(0.0, H);
    } else if (!strcmp(which, "zero_step")) {
        initialize();
        step(0.0, 0.0);
    } else if (!strcmp(which, "negative_step")) {
        initialize();
        step(0.0, -H);
    } else if (!strcmp(which, "step_from_the_past")) {
        initialize();
        step(0.0, H);
        step(0.0, H);
    } else if (!strcmp(which, "nan_input")) {
        initialize();
        set_real(vr, NAN);
    } else if (!strcmp(which, "infinite_input")) {
        initialize();
        set_real(vr, INFINITY);
    } else if (!strcmp(which, "fixed_parameter")) {
        initialize();
        set_real(vr, 1.0);
    } else if (!strcmp(which, "call_after_error")) {
        initialize();
        step(0.0, -H);
        step(0.0, H);
    } else if (!strcmp(which, "step_after_terminate")) {
        initialize();
        step(0.0, H);
        if (version == 2) CALL2(fmi2Terminate, instance);
        else CALL3(fmi3Terminate, instance);
        step(H, H);
    } else if (!strcmp(which, "reset")) {
        run_and_print(argc, argv, 6);
        if (version == 2) CALL2(fmi2Reset, instance);
        else CALL3(fmi3Reset, instance);
        run_and_print(argc, argv, 6);
    } else {
        fprintf(stderr, "misuse_host: no case %s\n", which);
        return 2;
    }
    if (fatal) return 0; /* the instance may not even be freed */
    if (version == 2) ((fmi2FreeInstanceTYPE *)symbol("fmi2FreeInstance"))(instance);
    else ((fmi3FreeInstanceTYPE *)symbol("fmi3FreeInstance"))(instance);
    dlclose(library);
    return 0;
}
