/*
 * fmu_host: a minimal FMI 2.0 and 3.0 co-simulation host in C, to show that our FMUs run
 * outside Python tools and load, run, free and unload cleanly, as real tools do, on Linux
 * and on Windows (built there, or with the mingw-w64 cross compiler and run under Wine). It
 * loads one or more extracted FMUs (comma-separated folders, all in one process), looks up
 * value references by name in each modelDescription.xml, applies NAME=VALUE (parameters
 * before initialization, to every FMU that has the variable), connects K.OUT->J.IN (the
 * output OUT of the K-th FMU to the input IN of the J-th, counted from 0), steps the FMUs in
 * the order given (Gauss-Seidel: each FMU's inputs are set from the latest outputs right
 * before its step; unconnected inputs hold their values) with t_k = t0 + k h, writes every
 * Real (Float64) output to CSV, then terminates, frees every instance, unloads every library
 * and leaves with exit().
 *
 *   fmu_host UNZIPDIR[,UNZIPDIR...] STOP_TIME STEP OUT.csv [NAME=VALUE ...] [K.OUT->J.IN ...]
 *   (OUT.csv "-": no table: the run's FMU calls and connections only)
 *
 * A pythonfmu FMU embeds CPython: run `fuzzyslip host-env` for the environment it needs
 * (docs/fmus.md).
 */
#if defined(_WIN32)
/* mingw-w64's own printf: %.17g correctly rounded, as glibc's (the Windows C runtime's may not be) */
#define __USE_MINGW_ANSI_STDIO 1
#endif
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(_WIN32)
#include <windows.h>
typedef HMODULE Library;
#define open_library(path) LoadLibraryA(path)
#define library_symbol(lib, name) ((void *)GetProcAddress(lib, name))
#define close_library(lib) FreeLibrary(lib)
#define PLATFORM2 "win64"
#define PLATFORM3 "x86_64-windows"
#define LIBRARY_EXTENSION ".dll"
#else
#include <dlfcn.h>
typedef void *Library;
#define open_library(path) dlopen(path, RTLD_NOW | RTLD_LOCAL)
#define library_symbol(lib, name) dlsym(lib, name)
#define close_library(lib) dlclose(lib)
#define PLATFORM2 "linux64"
#define PLATFORM3 "x86_64-linux"
#define LIBRARY_EXTENSION ".so"
#endif

#include "fmi2Functions.h"
#include "fmi3Functions.h"

#define MAX_VARS 512
#define MAX_FMUS 8
#define MAX_CONNECTIONS 64

typedef struct {
    char name[128];
    char causality[32];
    char type[16]; /* Real, Integer, Boolean, String (FMI 3.0: Float64, Int32, Boolean, String) */
    unsigned int vr;
} Variable;

typedef struct {
    char dir[4096];
    char *xml;
    int version; /* 2 or 3 */
    Variable vars[MAX_VARS];
    int nvars;
    Library lib;
    void *c;
} Fmu;

typedef struct {
    int source, target;
    unsigned int source_vr, target_vr;
} Connection;

static Fmu fmus[MAX_FMUS];
static int nfmus = 0;
static Connection connections[MAX_CONNECTIONS];
static int nconnections = 0;

static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *text = malloc(size + 1);
    if (fread(text, 1, size, f) != (size_t)size) { fclose(f); free(text); return NULL; }
    text[size] = '\0';
    fclose(f);
    return text;
}

/* Copy the value of attribute `name` found in [start, end) into out; 1 if found. */
static int attribute(const char *start, const char *end, const char *name, char *out, size_t size) {
    char key[64];
    snprintf(key, sizeof key, " %s=\"", name);
    const char *p = strstr(start, key);
    if (!p || p >= end) return 0;
    p += strlen(key);
    const char *q = strchr(p, '"');
    size_t n = (size_t)(q - p) < size - 1 ? (size_t)(q - p) : size - 1;
    memcpy(out, p, n);
    out[n] = '\0';
    return 1;
}

static void add_variable(Fmu *fmu, const char *tag, const char *tag_end, const char *type) {
    Variable *v = &fmu->vars[fmu->nvars++];
    char vr[32] = "";
    attribute(tag, tag_end, "name", v->name, sizeof v->name);
    attribute(tag, tag_end, "valueReference", vr, sizeof vr);
    if (!attribute(tag, tag_end, "causality", v->causality, sizeof v->causality)) strcpy(v->causality, "local");
    snprintf(v->type, sizeof v->type, "%s", type);
    v->vr = (unsigned int)strtoul(vr, NULL, 10);
}

/* FMI 2.0: <ScalarVariable ...><Real/></ScalarVariable>; FMI 3.0: <Float64 .../> and its kin. */
static int parse_model_description(Fmu *fmu, const char *xml, char *guid, char *identifier) {
    const char *root = strstr(xml, "<fmiModelDescription");
    const char *cs = strstr(xml, "<CoSimulation");
    if (!root || !cs) return 0;
    char version[16] = "";
    attribute(root, strchr(root, '>'), "fmiVersion", version, sizeof version);
    fmu->version = version[0] == '3' ? 3 : 2;
    attribute(root, strchr(root, '>'), fmu->version == 3 ? "instantiationToken" : "guid", guid, 128);
    attribute(cs, strchr(cs, '>'), "modelIdentifier", identifier, 128);
    const char *types[] = {"Real", "Integer", "Boolean", "String"};
    const char *types3[] = {"Float64", "Int32", "Boolean", "String"};
    if (fmu->version == 3) {
        const char *p = strstr(xml, "<ModelVariables");
        const char *end = p ? strstr(p, "</ModelVariables>") : NULL;
        while (p && end && (p = strchr(p + 1, '<')) && p < end && fmu->nvars < MAX_VARS)
            for (int i = 0; i < 4; i++) {
                size_t n = strlen(types3[i]);
                if (strncmp(p + 1, types3[i], n) == 0 && (p[n + 1] == ' ' || p[n + 1] == '\n'))
                    add_variable(fmu, p, strchr(p, '>'), types3[i]);
            }
        return 1;
    }
    const char *p = xml;
    while ((p = strstr(p, "<ScalarVariable")) && fmu->nvars < MAX_VARS) {
        const char *close = strstr(p, "</ScalarVariable>");
        const char *tag_end = strchr(p, '>');
        for (int i = 0; i < 4; i++) {
            char tag[16];
            snprintf(tag, sizeof tag, "<%s", types[i]);
            const char *t = strstr(tag_end, tag);
            if (t && (!close || t < close)) { add_variable(fmu, p, tag_end, types[i]); break; }
        }
        p = close ? close : tag_end;
    }
    return 1;
}

static Variable *find(Fmu *fmu, const char *name) {
    for (int i = 0; i < fmu->nvars; i++)
        if (strcmp(fmu->vars[i].name, name) == 0) return &fmu->vars[i];
    return NULL;
}

static int is_real(const Variable *v) { return !strcmp(v->type, "Real") || !strcmp(v->type, "Float64"); }

static void logger2(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                    fmi2String message, ...) {
    (void)env; (void)category;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s status %d] ", instance, (int)status);
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)category;
    fprintf(stderr, "[%s status %d] %s\n", (const char *)env, (int)status, message);
}

static void *symbol(Fmu *fmu, const char *name);

/* Free and unload everything loaded so far (last loaded first), then exit() normally. */
static void quit(int code) {
    for (int i = nfmus - 1; i >= 0; i--) {
        Fmu *fmu = &fmus[i];
        if (fmu->c) {
            if (fmu->version == 3) ((fmi3FreeInstanceTYPE *)symbol(fmu, "fmi3FreeInstance"))(fmu->c);
            else ((fmi2FreeInstanceTYPE *)symbol(fmu, "fmi2FreeInstance"))(fmu->c);
        }
        if (fmu->lib) close_library(fmu->lib);
        free(fmu->xml);
    }
    exit(code);
}

static void *symbol(Fmu *fmu, const char *name) {
    void *f = library_symbol(fmu->lib, name);
    if (!f) {
        fprintf(stderr, "error: %s: %s not exported\n", fmu->dir, name);
        fmu->c = NULL; /* nothing more to call on it */
        quit(2);
    }
    return f;
}

static double t = 0.0;

static void check(Fmu *fmu, const char *call, int status) {
    if (status > 1) { /* worse than warning, in both versions */
        fprintf(stderr, "error: %s: %s returned %d at t = %g\n", fmu->dir, call, status, t);
        quit(3);
    }
}

/* One FMI call of either version: CALL(fmu, Name, args...) calls fmi2Name or fmi3Name. */
#define CALL2(fmu, name, ...) check(fmu, #name, ((name##TYPE *)symbol(fmu, #name))(__VA_ARGS__))

static void set_real(Fmu *fmu, unsigned int vr, double x) {
    if (fmu->version == 3) CALL2(fmu, fmi3SetFloat64, fmu->c, &vr, 1, &x, 1);
    else CALL2(fmu, fmi2SetReal, fmu->c, &vr, 1, &x);
}

static void get_reals(Fmu *fmu, const unsigned int *vrs, int n, double *values) {
    if (n == 0) return;
    if (fmu->version == 3) CALL2(fmu, fmi3GetFloat64, fmu->c, vrs, (size_t)n, values, (size_t)n);
    else CALL2(fmu, fmi2GetReal, fmu->c, vrs, (size_t)n, values);
}

static void set_value(Fmu *fmu, Variable *v, const char *value) {
    if (is_real(v)) {
        set_real(fmu, v->vr, atof(value));
    } else if (!strcmp(v->type, "Boolean")) {
        if (fmu->version == 3) {
            fmi3Boolean x = strcmp(value, "true") == 0;
            CALL2(fmu, fmi3SetBoolean, fmu->c, &v->vr, 1, &x, 1);
        } else {
            fmi2Boolean x = strcmp(value, "true") == 0;
            CALL2(fmu, fmi2SetBoolean, fmu->c, &v->vr, 1, &x);
        }
    } else if (!strcmp(v->type, "String")) {
        if (fmu->version == 3) CALL2(fmu, fmi3SetString, fmu->c, &v->vr, 1, &value, 1);
        else CALL2(fmu, fmi2SetString, fmu->c, &v->vr, 1, &value);
    } else {
        int x = atoi(value);
        if (fmu->version == 3) CALL2(fmu, fmi3SetInt32, fmu->c, &v->vr, 1, &x, 1);
        else CALL2(fmu, fmi2SetInteger, fmu->c, &v->vr, 1, &x);
    }
}

/* The connected inputs of FMU `k` from the latest outputs. */
static void exchange(int k) {
    for (int i = 0; i < nconnections; i++) {
        Connection *c = &connections[i];
        if (c->target != k) continue;
        double x;
        get_reals(&fmus[c->source], &c->source_vr, 1, &x);
        set_real(&fmus[k], c->target_vr, x);
    }
}

static Variable *variable_of(int k, const char *name, const char *causality, const char *argument) {
    Variable *v = k >= 0 && k < nfmus ? find(&fmus[k], name) : NULL;
    if (!v || !is_real(v) || strcmp(v->causality, causality) != 0) {
        fprintf(stderr, "error: '%s': FMU %d has no real %s '%s'\n", argument, k, causality, name);
        quit(1);
    }
    return v;
}

static void add_connection(const char *argument) {
    char source[128], target[128];
    int from, to;
    if (nconnections == MAX_CONNECTIONS ||
        sscanf(argument, "%d.%127[^-]->%d.%127s", &from, source, &to, target) != 4) {
        fprintf(stderr, "error: '%s' must read K.OUTPUT->J.INPUT (at most %d)\n", argument, MAX_CONNECTIONS);
        quit(1);
    }
    Connection *c = &connections[nconnections++];
    c->source = from;
    c->target = to;
    c->source_vr = variable_of(from, source, "output", argument)->vr;
    c->target_vr = variable_of(to, target, "input", argument)->vr;
}

static void load(const char *dir, double stop) {
    if (nfmus == MAX_FMUS) { fprintf(stderr, "error: at most %d FMUs\n", MAX_FMUS); quit(1); }
    Fmu *fmu = &fmus[nfmus++];
    snprintf(fmu->dir, sizeof fmu->dir, "%s", dir);
    char path[4400], guid[128] = "", identifier[128] = "";
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    fmu->xml = read_file(path);
    if (!fmu->xml || !parse_model_description(fmu, fmu->xml, guid, identifier)) {
        fprintf(stderr, "error: %s: cannot read a co-simulation model description\n", path);
        quit(1);
    }
    snprintf(path, sizeof path, "%s/binaries/%s/%s%s", dir, fmu->version == 3 ? PLATFORM3 : PLATFORM2, identifier,
             LIBRARY_EXTENSION);
    fmu->lib = open_library(path);
    if (!fmu->lib) { fprintf(stderr, "error: cannot load %s\n", path); quit(2); }
    char resources[4400];
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    if (fmu->version == 3) {
        fmu->c = ((fmi3InstantiateCoSimulationTYPE *)symbol(fmu, "fmi3InstantiateCoSimulation"))(
            "host", guid, resources, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, (void *)"host", logger3,
            NULL);
    } else {
        static const fmi2CallbackFunctions callbacks = {logger2, calloc, free, NULL, NULL};
        fmu->c = ((fmi2InstantiateTYPE *)symbol(fmu, "fmi2Instantiate"))("host", fmi2CoSimulation, guid, resources,
                                                                         &callbacks, fmi2False, fmi2False);
        if (fmu->c) CALL2(fmu, fmi2SetupExperiment, fmu->c, fmi2False, 0.0, 0.0, fmi2True, stop);
    }
    if (!fmu->c) { fprintf(stderr, "error: %s: instantiation failed\n", dir); quit(2); }
}

int main(int argc, char **argv) {
    if (argc < 5) {
        fprintf(stderr, "usage: %s UNZIPDIR[,UNZIPDIR...] STOP_TIME STEP OUT.csv [NAME=VALUE ...] [K.OUT->J.IN ...]\n",
                argv[0]);
        return 1;
    }
    double stop = atof(argv[2]), h = atof(argv[3]);
    char dirs[8192];
    snprintf(dirs, sizeof dirs, "%s", argv[1]);
    for (char *dir = strtok(dirs, ","); dir; dir = strtok(NULL, ",")) load(dir, stop);
    for (int i = 5; i < argc; i++) {
        if (strstr(argv[i], "->")) {
            add_connection(argv[i]);
            continue;
        }
        char name[128];
        const char *eq = strchr(argv[i], '=');
        if (!eq) { fprintf(stderr, "error: '%s' must read NAME=VALUE or K.OUT->J.IN\n", argv[i]); quit(1); }
        snprintf(name, sizeof name, "%.*s", (int)(eq - argv[i]), argv[i]);
        int applied = 0;
        for (int k = 0; k < nfmus; k++) {
            Variable *v = find(&fmus[k], name);
            if (v) {
                set_value(&fmus[k], v, eq + 1);
                applied = 1;
            }
        }
        if (!applied) { fprintf(stderr, "error: no FMU has a variable '%s'\n", name); quit(1); }
    }
    for (int k = 0; k < nfmus; k++) {
        Fmu *fmu = &fmus[k];
        if (fmu->version == 3) CALL2(fmu, fmi3EnterInitializationMode, fmu->c, fmi3False, 0.0, 0.0, fmi3True, stop);
        else CALL2(fmu, fmi2EnterInitializationMode, fmu->c);
    }
    for (int k = 0; k < nfmus; k++) { /* the inputs of the start point, in the stepping order */
        exchange(k);
        Fmu *fmu = &fmus[k];
        if (fmu->version == 3) CALL2(fmu, fmi3ExitInitializationMode, fmu->c);
        else CALL2(fmu, fmi2ExitInitializationMode, fmu->c);
    }

    static unsigned int out_vr[MAX_FMUS][MAX_VARS];
    int nout[MAX_FMUS] = {0};
    /* OUT.csv "-": no table, only the FMUs' calls and the connections (the floor of a master's cost) */
    FILE *csv = strcmp(argv[4], "-") == 0 ? NULL : fopen(argv[4], "w");
    if (!csv && strcmp(argv[4], "-") != 0) { fprintf(stderr, "error: cannot write %s\n", argv[4]); quit(1); }
    if (csv) fprintf(csv, "time");
    for (int k = 0; k < nfmus && csv; k++)
        for (int i = 0; i < fmus[k].nvars; i++) {
            Variable *v = &fmus[k].vars[i];
            if (strcmp(v->causality, "output") == 0 && is_real(v)) {
                out_vr[k][nout[k]++] = v->vr;
                if (nfmus > 1) fprintf(csv, ",%d.%s", k, v->name);
                else fprintf(csv, ",%s", v->name);
            }
        }
    if (csv) fprintf(csv, "\n");
    double values[MAX_VARS];
    long steps = (long)(stop / h + 0.5);
    for (long n = 0; n <= steps; n++) {
        t = n * h;
        if (csv) {
            fprintf(csv, "%.17g", t);
            for (int k = 0; k < nfmus; k++) {
                get_reals(&fmus[k], out_vr[k], nout[k], values);
                for (int i = 0; i < nout[k]; i++) fprintf(csv, ",%.17g", values[i]);
            }
            fprintf(csv, "\n");
        }
        if (n < steps)
            for (int k = 0; k < nfmus; k++) {
                Fmu *fmu = &fmus[k];
                exchange(k);
                if (fmu->version == 3) {
                    fmi3Boolean event, terminate, early;
                    fmi3Float64 last;
                    CALL2(fmu, fmi3DoStep, fmu->c, t, h, fmi3True, &event, &terminate, &early, &last);
                } else {
                    CALL2(fmu, fmi2DoStep, fmu->c, t, h, fmi2True);
                }
            }
    }
    if (csv) fclose(csv);
    for (int k = 0; k < nfmus; k++) {
        Fmu *fmu = &fmus[k];
        if (fmu->version == 3) CALL2(fmu, fmi3Terminate, fmu->c);
        else CALL2(fmu, fmi2Terminate, fmu->c);
    }
    quit(0);
    return 0;
}
