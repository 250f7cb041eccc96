/*
 * fmu_host: a minimal FMI 2.0 co-simulation host in C, to show that our FMUs run outside
 * Python tools. It loads an extracted FMU, looks up value references by name in its
 * modelDescription.xml, applies NAME=VALUE (parameters before initialization, inputs held
 * constant), steps with t_k = t0 + k h and writes every Real output to CSV.
 *
 *   fmu_host UNZIPDIR STOP_TIME STEP OUT.csv [NAME=VALUE ...]
 *
 * A pythonfmu FMU embeds CPython: preload libpython and put the packages it imports on
 * PYTHONPATH (docs/fmus.md).
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define MAX_VARS 512

typedef struct {
    char name[128];
    char causality[32];
    char type[16];
    unsigned int vr;
} Variable;

static Variable vars[MAX_VARS];
static int nvars = 0;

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

static int parse_model_description(const char *xml, char *guid, char *identifier) {
    const char *root = strstr(xml, "<fmiModelDescription");
    const char *cs = strstr(xml, "<CoSimulation");
    if (!root || !cs) return 0;
    attribute(root, strchr(root, '>'), "guid", guid, 128);
    attribute(cs, strchr(cs, '>'), "modelIdentifier", identifier, 128);
    const char *p = xml;
    while ((p = strstr(p, "<ScalarVariable")) && nvars < MAX_VARS) {
        const char *close = strstr(p, "</ScalarVariable>");
        const char *tag_end = strchr(p, '>');
        Variable *v = &vars[nvars];
        char vr[32] = "";
        attribute(p, tag_end, "name", v->name, sizeof v->name);
        attribute(p, tag_end, "valueReference", vr, sizeof vr);
        if (!attribute(p, tag_end, "causality", v->causality, sizeof v->causality))
            strcpy(v->causality, "local");
        const char *types[] = {"Real", "Integer", "Boolean", "String"};
        for (int i = 0; i < 4; i++) {
            char tag[16];
            snprintf(tag, sizeof tag, "<%s", types[i]);
            const char *t = strstr(tag_end, tag);
            if (t && (!close || t < close)) { strcpy(v->type, types[i]); break; }
        }
        v->vr = (unsigned int)strtoul(vr, NULL, 10);
        nvars++;
        p = close ? close : tag_end;
    }
    return 1;
}

static Variable *find(const char *name) {
    for (int i = 0; i < nvars; i++)
        if (strcmp(vars[i].name, name) == 0) return &vars[i];
    return NULL;
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env; (void)category;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s status %d] ", instance, (int)status);
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

/* Leave without running exit handlers once the FMU library is loaded: pythonfmu 0.7
 * finalizes its embedded interpreter from a library destructor, and with numpy loaded the
 * process can then abort in libgfortran's teardown (docs/fmus.md). */
static void quit(int code) {
    fflush(NULL);
    _exit(code);
}

#define LOAD(name) \
    name##TYPE *name = (name##TYPE *)dlsym(lib, #name); \
    if (!name) { fprintf(stderr, "error: %s not exported\n", #name); quit(2); }
#define CHECK(call) \
    do { fmi2Status s_ = (call); \
         if (s_ > fmi2Warning) { fprintf(stderr, "error: %s returned %d at t = %g\n", #call, (int)s_, t); quit(3); } \
    } while (0)

int main(int argc, char **argv) {
    if (argc < 5) {
        fprintf(stderr, "usage: %s UNZIPDIR STOP_TIME STEP OUT.csv [NAME=VALUE ...]\n", argv[0]);
        return 1;
    }
    const char *dir = argv[1];
    double stop = atof(argv[2]), h = atof(argv[3]), t = 0.0;
    char path[4096], guid[128] = "", identifier[128] = "";
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    char *xml = read_file(path);
    if (!xml || !parse_model_description(xml, guid, identifier)) {
        fprintf(stderr, "error: %s: cannot read a co-simulation model description\n", path);
        return 1;
    }
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, identifier);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "error: %s\n", dlerror()); quit(2); }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2DoStep) LOAD(fmi2GetReal) LOAD(fmi2SetReal)
    LOAD(fmi2SetInteger) LOAD(fmi2SetBoolean) LOAD(fmi2SetString) LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    char resources[4200];
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, guid, resources, &callbacks, fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "error: fmi2Instantiate failed\n"); quit(2); }
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, stop));
    for (int i = 5; i < argc; i++) {
        char name[128];
        const char *eq = strchr(argv[i], '=');
        if (!eq) { fprintf(stderr, "error: '%s' must read NAME=VALUE\n", argv[i]); quit(1); }
        snprintf(name, sizeof name, "%.*s", (int)(eq - argv[i]), argv[i]);
        Variable *v = find(name);
        if (!v) { fprintf(stderr, "error: the FMU has no variable '%s'\n", name); quit(1); }
        const char *value = eq + 1;
        if (strcmp(v->type, "Real") == 0) { fmi2Real x = atof(value); CHECK(fmi2SetReal(c, &v->vr, 1, &x)); }
        else if (strcmp(v->type, "Integer") == 0) { fmi2Integer x = atoi(value); CHECK(fmi2SetInteger(c, &v->vr, 1, &x)); }
        else if (strcmp(v->type, "Boolean") == 0) { fmi2Boolean x = strcmp(value, "true") == 0; CHECK(fmi2SetBoolean(c, &v->vr, 1, &x)); }
        else { fmi2String x = value; CHECK(fmi2SetString(c, &v->vr, 1, &x)); }
    }
    CHECK(fmi2EnterInitializationMode(c));
    CHECK(fmi2ExitInitializationMode(c));

    unsigned int out_vr[MAX_VARS];
    int nout = 0;
    FILE *csv = fopen(argv[4], "w");
    if (!csv) { fprintf(stderr, "error: cannot write %s\n", argv[4]); quit(1); }
    fprintf(csv, "time");
    for (int i = 0; i < nvars; i++)
        if (strcmp(vars[i].causality, "output") == 0 && strcmp(vars[i].type, "Real") == 0) {
            out_vr[nout++] = vars[i].vr;
            fprintf(csv, ",%s", vars[i].name);
        }
    fprintf(csv, "\n");
    fmi2Real values[MAX_VARS];
    long steps = (long)(stop / h + 0.5);
    for (long k = 0; k <= steps; k++) {
        t = k * h;
        CHECK(fmi2GetReal(c, out_vr, nout, values));
        fprintf(csv, "%.17g", t);
        for (int i = 0; i < nout; i++) fprintf(csv, ",%.17g", values[i]);
        fprintf(csv, "\n");
        if (k < steps) CHECK(fmi2DoStep(c, t, h, fmi2True));
    }
    fclose(csv);
    CHECK(fmi2Terminate(c));
    fmi2FreeInstance(c);
    free(xml);
    quit(0);
    return 0;
}
