/*
 * fmu_host: a minimal FMI 2.0 co-simulation host in C, to show that our FMUs run outside
 * Python tools and load, run, free and unload cleanly, as real tools do. It loads one or
 * more extracted FMUs (comma-separated folders, all in one process, unconnected), looks up
 * value references by name in each modelDescription.xml, applies NAME=VALUE (parameters
 * before initialization, inputs held constant; to every FMU that has the variable), steps
 * with t_k = t0 + k h, writes every Real output to CSV, then terminates, frees every
 * instance, dlcloses every library and leaves with exit().
 *
 *   fmu_host UNZIPDIR[,UNZIPDIR...] STOP_TIME STEP OUT.csv [NAME=VALUE ...]
 *
 * A pythonfmu FMU embeds CPython: run `fuzzyslip host-env` for the environment it needs
 * (docs/fmus.md).
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_VARS 512
#define MAX_FMUS 8

typedef struct {
    char name[128];
    char causality[32];
    char type[16];
    unsigned int vr;
} Variable;

typedef struct {
    char dir[4096];
    char *xml;
    Variable vars[MAX_VARS];
    int nvars;
    void *lib;
    fmi2Component c;
    fmi2InstantiateTYPE *fmi2Instantiate;
    fmi2SetupExperimentTYPE *fmi2SetupExperiment;
    fmi2EnterInitializationModeTYPE *fmi2EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *fmi2ExitInitializationMode;
    fmi2DoStepTYPE *fmi2DoStep;
    fmi2GetRealTYPE *fmi2GetReal;
    fmi2SetRealTYPE *fmi2SetReal;
    fmi2SetIntegerTYPE *fmi2SetInteger;
    fmi2SetBooleanTYPE *fmi2SetBoolean;
    fmi2SetStringTYPE *fmi2SetString;
    fmi2TerminateTYPE *fmi2Terminate;
    fmi2FreeInstanceTYPE *fmi2FreeInstance;
} Fmu;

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

static int parse_model_description(Fmu *fmu, const char *xml, char *guid, char *identifier) {
    const char *root = strstr(xml, "<fmiModelDescription");
    const char *cs = strstr(xml, "<CoSimulation");
    if (!root || !cs) return 0;
    attribute(root, strchr(root, '>'), "guid", guid, 128);
    attribute(cs, strchr(cs, '>'), "modelIdentifier", identifier, 128);
    const char *p = xml;
    while ((p = strstr(p, "<ScalarVariable")) && fmu->nvars < MAX_VARS) {
        const char *close = strstr(p, "</ScalarVariable>");
        const char *tag_end = strchr(p, '>');
        Variable *v = &fmu->vars[fmu->nvars];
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
        fmu->nvars++;
        p = close ? close : tag_end;
    }
    return 1;
}

static Variable *find(Fmu *fmu, const char *name) {
    for (int i = 0; i < fmu->nvars; i++)
        if (strcmp(fmu->vars[i].name, name) == 0) return &fmu->vars[i];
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

static Fmu fmus[MAX_FMUS];
static int nfmus = 0;

/* Free and unload everything loaded so far (last loaded first), then exit() normally. */
static void quit(int code) {
    for (int i = nfmus - 1; i >= 0; i--) {
        if (fmus[i].c) fmus[i].fmi2FreeInstance(fmus[i].c);
        if (fmus[i].lib) dlclose(fmus[i].lib);
        free(fmus[i].xml);
    }
    exit(code);
}

#define LOAD(name) \
    fmu->name = (name##TYPE *)dlsym(fmu->lib, #name); \
    if (!fmu->name) { fprintf(stderr, "error: %s: %s not exported\n", fmu->dir, #name); quit(2); }
#define CHECK(call) \
    do { fmi2Status s_ = (call); \
         if (s_ > fmi2Warning) { fprintf(stderr, "error: %s: %s returned %d at t = %g\n", fmu->dir, #call, (int)s_, t); quit(3); } \
    } while (0)

int main(int argc, char **argv) {
    if (argc < 5) {
        fprintf(stderr, "usage: %s UNZIPDIR[,UNZIPDIR...] STOP_TIME STEP OUT.csv [NAME=VALUE ...]\n", argv[0]);
        return 1;
    }
    double stop = atof(argv[2]), h = atof(argv[3]), t = 0.0;
    char dirs[8192];
    snprintf(dirs, sizeof dirs, "%s", argv[1]);
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    for (char *dir = strtok(dirs, ","); dir; dir = strtok(NULL, ",")) {
        if (nfmus == MAX_FMUS) { fprintf(stderr, "error: at most %d FMUs\n", MAX_FMUS); quit(1); }
        Fmu *fmu = &fmus[nfmus++];
        snprintf(fmu->dir, sizeof fmu->dir, "%s", dir);
        char path[4200], guid[128] = "", identifier[128] = "";
        snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
        fmu->xml = read_file(path);
        if (!fmu->xml || !parse_model_description(fmu, fmu->xml, guid, identifier)) {
            fprintf(stderr, "error: %s: cannot read a co-simulation model description\n", path);
            quit(1);
        }
        snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, identifier);
        fmu->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
        if (!fmu->lib) { fprintf(stderr, "error: %s\n", dlerror()); quit(2); }
        LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
        LOAD(fmi2ExitInitializationMode) LOAD(fmi2DoStep) LOAD(fmi2GetReal) LOAD(fmi2SetReal)
        LOAD(fmi2SetInteger) LOAD(fmi2SetBoolean) LOAD(fmi2SetString) LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)
        char resources[4200];
        snprintf(resources, sizeof resources, "file://%s/resources", dir);
        fmu->c = fmu->fmi2Instantiate("host", fmi2CoSimulation, guid, resources, &callbacks, fmi2False, fmi2False);
        if (!fmu->c) { fprintf(stderr, "error: %s: fmi2Instantiate failed\n", dir); quit(2); }
        CHECK(fmu->fmi2SetupExperiment(fmu->c, fmi2False, 0.0, 0.0, fmi2True, stop));
    }
    for (int i = 5; i < argc; i++) {
        char name[128];
        const char *eq = strchr(argv[i], '=');
        if (!eq) { fprintf(stderr, "error: '%s' must read NAME=VALUE\n", argv[i]); quit(1); }
        snprintf(name, sizeof name, "%.*s", (int)(eq - argv[i]), argv[i]);
        const char *value = eq + 1;
        int applied = 0;
        for (int k = 0; k < nfmus; k++) {
            Fmu *fmu = &fmus[k];
            Variable *v = find(fmu, name);
            if (!v) continue;
            applied = 1;
            if (strcmp(v->type, "Real") == 0) {
                fmi2Real x = atof(value);
                CHECK(fmu->fmi2SetReal(fmu->c, &v->vr, 1, &x));
            } else if (strcmp(v->type, "Integer") == 0) {
                fmi2Integer x = atoi(value);
                CHECK(fmu->fmi2SetInteger(fmu->c, &v->vr, 1, &x));
            } else if (strcmp(v->type, "Boolean") == 0) {
                fmi2Boolean x = strcmp(value, "true") == 0;
                CHECK(fmu->fmi2SetBoolean(fmu->c, &v->vr, 1, &x));
            } else {
                fmi2String x = value;
                CHECK(fmu->fmi2SetString(fmu->c, &v->vr, 1, &x));
            }
        }
        if (!applied) { fprintf(stderr, "error: no FMU has a variable '%s'\n", name); quit(1); }
    }
    for (int k = 0; k < nfmus; k++) {
        Fmu *fmu = &fmus[k];
        CHECK(fmu->fmi2EnterInitializationMode(fmu->c));
        CHECK(fmu->fmi2ExitInitializationMode(fmu->c));
    }

    static unsigned int out_vr[MAX_FMUS][MAX_VARS];
    int nout[MAX_FMUS] = {0};
    FILE *csv = fopen(argv[4], "w");
    if (!csv) { fprintf(stderr, "error: cannot write %s\n", argv[4]); quit(1); }
    fprintf(csv, "time");
    for (int k = 0; k < nfmus; k++)
        for (int i = 0; i < fmus[k].nvars; i++) {
            Variable *v = &fmus[k].vars[i];
            if (strcmp(v->causality, "output") == 0 && strcmp(v->type, "Real") == 0) {
                out_vr[k][nout[k]++] = v->vr;
                if (nfmus > 1) fprintf(csv, ",%d.%s", k, v->name);
                else fprintf(csv, ",%s", v->name);
            }
        }
    fprintf(csv, "\n");
    fmi2Real values[MAX_VARS];
    long steps = (long)(stop / h + 0.5);
    for (long n = 0; n <= steps; n++) {
        t = n * h;
        fprintf(csv, "%.17g", t);
        for (int k = 0; k < nfmus; k++) {
            Fmu *fmu = &fmus[k];
            CHECK(fmu->fmi2GetReal(fmu->c, out_vr[k], nout[k], values));
            for (int i = 0; i < nout[k]; i++) fprintf(csv, ",%.17g", values[i]);
        }
        fprintf(csv, "\n");
        if (n < steps)
            for (int k = 0; k < nfmus; k++) {
                Fmu *fmu = &fmus[k];
                CHECK(fmu->fmi2DoStep(fmu->c, t, h, fmi2True));
            }
    }
    fclose(csv);
    for (int k = 0; k < nfmus; k++) {
        Fmu *fmu = &fmus[k];
        CHECK(fmu->fmi2Terminate(fmu->c));
    }
    quit(0);
    return 0;
}
