/* An FMI 2.0 Co-Simulation harness in plain C for the platform tests
 * (tests/fmu/test_windows.py): the same source is compiled with gcc
 * against the Linux library (dlopen) and with mingw-w64 against the
 * Windows DLL (LoadLibraryW, run under Wine), and both print every output
 * of every step as C99 hex floats, so the two runs compare bit for bit.
 *
 *   harness LIBRARY RESOURCE_URI GUID STEPS H VR[,VR...] [INPUT_VR=VALUE ...]
 *
 * Prints, in order: "step K t v1 v2 ..." per step; "restore ok" when a
 * state saved at STEPS/2, serialized, deserialized and restored repeats
 * the second half bit for bit; the statuses of the bad calls (illegal
 * sequence, NaN input, corrupt state) and that the instance still steps;
 * "unload ok" when the library is gone from the process after it is freed
 * (and loads again). Any failure prints "FAIL ..." and exits 1. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>

#ifdef _WIN32
#include <windows.h>
#include <shellapi.h>
typedef HMODULE lib_t;
static lib_t lib_open(const char *path) {
    wchar_t w[4096];
    if (!MultiByteToWideChar(CP_UTF8, 0, path, -1, w, 4096)) return NULL;
    return LoadLibraryW(w);
}
static void *lib_sym(lib_t l, const char *name) { return (void *)GetProcAddress(l, name); }
static void lib_close(lib_t l) { FreeLibrary(l); }
static int lib_loaded(const char *path) {
    const char *base = strrchr(path, '/');
    const char *b2 = strrchr(path, '\\');
    if (b2 > base) base = b2;
    base = base ? base + 1 : path;
    return GetModuleHandleA(base) != NULL;
}
#else
#include <dlfcn.h>
typedef void *lib_t;
static lib_t lib_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(lib_t l, const char *name) { return dlsym(l, name); }
static void lib_close(lib_t l) { dlclose(l); }
static int lib_loaded(const char *path) {
    void *h = dlopen(path, RTLD_NOW | RTLD_NOLOAD);
    if (h) dlclose(h);
    return h != NULL;
}
#endif

typedef void *fmi2Component;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Status;
typedef struct {
    void (*logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} fmi2CallbackFunctions;

static void logger(void *env, const char *name, fmi2Status st, const char *cat, const char *msg, ...) {
    (void)env;
    va_list ap;
    va_start(ap, msg);
    fprintf(stderr, "[%s %d %s] ", name, st, cat);
    vfprintf(stderr, msg, ap);
    fputc('\n', stderr);
    va_end(ap);
}

#define FUNCS(X) \
    X(fmi2Component, fmi2Instantiate, (const char *, int, const char *, const char *, const fmi2CallbackFunctions *, int, int)) \
    X(fmi2Status, fmi2SetupExperiment, (fmi2Component, int, double, double, int, double)) \
    X(fmi2Status, fmi2EnterInitializationMode, (fmi2Component)) \
    X(fmi2Status, fmi2ExitInitializationMode, (fmi2Component)) \
    X(fmi2Status, fmi2DoStep, (fmi2Component, double, double, int)) \
    X(fmi2Status, fmi2GetReal, (fmi2Component, const fmi2ValueReference *, size_t, double *)) \
    X(fmi2Status, fmi2SetReal, (fmi2Component, const fmi2ValueReference *, size_t, const double *)) \
    X(fmi2Status, fmi2GetFMUstate, (fmi2Component, fmi2FMUstate *)) \
    X(fmi2Status, fmi2SetFMUstate, (fmi2Component, fmi2FMUstate)) \
    X(fmi2Status, fmi2FreeFMUstate, (fmi2Component, fmi2FMUstate *)) \
    X(fmi2Status, fmi2SerializedFMUstateSize, (fmi2Component, fmi2FMUstate, size_t *)) \
    X(fmi2Status, fmi2SerializeFMUstate, (fmi2Component, fmi2FMUstate, char *, size_t)) \
    X(fmi2Status, fmi2DeSerializeFMUstate, (fmi2Component, const char *, size_t, fmi2FMUstate *)) \
    X(fmi2Status, fmi2Terminate, (fmi2Component)) \
    X(void, fmi2FreeInstance, (fmi2Component))

#define DECLARE(ret, name, args) static ret(*p_##name) args;
FUNCS(DECLARE)

static int load(lib_t l) {
#define LOAD(ret, name, args) \
    if (!(p_##name = (ret(*) args)lib_sym(l, #name))) { printf("FAIL no symbol %s\n", #name); return 0; }
    FUNCS(LOAD)
    return 1;
}

#define CHECK(call) do { fmi2Status s_ = (call); if (s_ != 0) { printf("FAIL %s returned %d\n", #call, s_); exit(1); } } while (0)

static fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
static const char *uri, *guid;
static fmi2ValueReference vrs[4096], in_vr[16];
static double in_val[16];
static size_t nvr, nin;

static fmi2Component start(const char *name) {
    fmi2Component c = p_fmi2Instantiate(name, 1, guid, uri, &cb, 0, 0);
    if (!c) { printf("FAIL fmi2Instantiate returned NULL\n"); exit(1); }
    CHECK(p_fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0));
    CHECK(p_fmi2EnterInitializationMode(c));
    if (nin) CHECK(p_fmi2SetReal(c, in_vr, nin, in_val));
    CHECK(p_fmi2ExitInitializationMode(c));
    return c;
}

/* Runs steps [k0, k1) of size h from t = k0 h; prints them when `print`,
 * stores them in `out` (nvr values per step) when not NULL. */
static void run(fmi2Component c, int k0, int k1, double h, int print, double *out) {
    double y[4096];
    for (int k = k0; k < k1; k++) {
        CHECK(p_fmi2DoStep(c, k * h, h, 1));
        CHECK(p_fmi2GetReal(c, vrs, nvr, y));
        if (print) {
            printf("step %d %a", k + 1, (k + 1) * h);
            for (size_t i = 0; i < nvr; i++) printf(" %a", y[i]);
            printf("\n");
        }
        if (out) memcpy(out + (size_t)(k - k0) * nvr, y, nvr * sizeof(double));
    }
}

int main(int argc, char **argv) {
#ifdef _WIN32
    /* main's argv is in the ANSI code page: take the wide command line and
     * pass UTF-8 on (a DLL path with non-ASCII characters). */
    {
        int wargc = 0;
        wchar_t **wargv = CommandLineToArgvW(GetCommandLineW(), &wargc);
        char **u = calloc((size_t)wargc + 1, sizeof(char *));
        for (int i = 0; wargv && i < wargc; i++) {
            int n = WideCharToMultiByte(CP_UTF8, 0, wargv[i], -1, NULL, 0, NULL, NULL);
            u[i] = malloc((size_t)n);
            WideCharToMultiByte(CP_UTF8, 0, wargv[i], -1, u[i], n, NULL, NULL);
        }
        if (wargv) {
            argc = wargc;
            argv = u;
        }
    }
#endif
    if (argc < 7) {
        fprintf(stderr, "usage: harness LIBRARY RESOURCE_URI GUID STEPS H VR[,VR...] [VR=VALUE ...]\n");
        return 2;
    }
    const char *path = argv[1];
    uri = argv[2];
    guid = argv[3];
    int steps = atoi(argv[4]);
    double h = atof(argv[5]);
    for (char *p = argv[6]; *p && nvr < 4096;) {
        vrs[nvr++] = (fmi2ValueReference)strtoul(p, &p, 10);
        if (*p == ',') p++;
    }
    for (int i = 7; i < argc && nin < 16; i++) {
        char *eq = strchr(argv[i], '=');
        if (!eq) continue;
        in_vr[nin] = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
        in_val[nin++] = atof(eq + 1);
    }
    for (int round = 0; round < 2; round++) {
        lib_t l = lib_open(path);
        if (!l) { printf("FAIL cannot load %s\n", path); return 1; }
        if (!load(l)) return 1;
        fmi2Component c = start("harness");
        int half = steps / 2;
        run(c, 0, half, h, round == 0, NULL);
        fmi2FMUstate s = NULL, s2 = NULL;
        CHECK(p_fmi2GetFMUstate(c, &s));
        size_t size = 0;
        CHECK(p_fmi2SerializedFMUstateSize(c, s, &size));
        char *blob = malloc(size);
        CHECK(p_fmi2SerializeFMUstate(c, s, blob, size));
        double *a = malloc(sizeof(double) * nvr * (size_t)(steps - half + 1));
        double *b = malloc(sizeof(double) * nvr * (size_t)(steps - half + 1));
        run(c, half, steps, h, round == 0, a);
        CHECK(p_fmi2DeSerializeFMUstate(c, blob, size, &s2));
        CHECK(p_fmi2SetFMUstate(c, s2));
        run(c, half, steps, h, 0, b);
        if (memcmp(a, b, sizeof(double) * nvr * (size_t)(steps - half)) != 0) { printf("FAIL restore differs\n"); return 1; }
        if (round == 0) {
            printf("restore ok (%zu bytes)\n", size);
            /* Bad calls: each refused, the instance still usable. */
            fmi2Component d = p_fmi2Instantiate("bad", 1, guid, uri, &cb, 0, 0);
            printf("doStep before init: %d\n", p_fmi2DoStep(d, 0.0, h, 1));
            p_fmi2FreeInstance(d);
            if (nin) {
                double nan_in = NAN;
                printf("NaN input: %d\n", p_fmi2SetReal(c, in_vr, 1, &nan_in));
                CHECK(p_fmi2SetReal(c, in_vr, 1, in_val));
            }
            char *junk = malloc(size);
            memcpy(junk, blob, size);
            for (size_t i = size / 3; i < size; i += 7) junk[i] ^= 0x5a;
            fmi2FMUstate bad = NULL;
            fmi2Status ds = p_fmi2DeSerializeFMUstate(c, junk, size, &bad);
            printf("corrupt state: %d\n", ds);
            if (ds == 0) { printf("FAIL a corrupt state was taken\n"); return 1; }
            free(junk);
            run(c, steps, steps + 1, h, 0, a);
            printf("still steps\n");
        }
        p_fmi2FreeFMUstate(c, &s);
        p_fmi2FreeFMUstate(c, &s2);
        free(blob);
        free(a);
        free(b);
        CHECK(p_fmi2Terminate(c));
        p_fmi2FreeInstance(c);
        lib_close(l);
        if (lib_loaded(path)) { printf("FAIL the library stays loaded after it is freed\n"); return 1; }
    }
    printf("unload ok\n");
    return 0;
}
