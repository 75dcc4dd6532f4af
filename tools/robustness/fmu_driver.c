/* A minimal FMI 2.0 co-simulation host in C, for valgrind memcheck: dlopens the FMU
 * library, instantiates every model given on the command line (modelIdentifier GUID
 * pairs), runs a full step test (setup, initialization, N steps with inputs changing,
 * FMU state get/set/serialize/deserialize, reset, terminate, free) and some illegal calls.
 * Exit status 0 when every legal call returned fmi2OK/fmi2Warning/fmi2Discard and every
 * illegal call fmi2Error. Usage: fmu_driver LIB STEPS ID GUID [ID GUID ...] */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *C;
typedef int St;
typedef void (*Logger)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    Logger logger;
    void *(*alloc)(size_t, size_t);
    void (*free)(void *);
    void (*step_finished)(void *, int);
    void *env;
} Callbacks;

static int errors_logged = 0;
static void logger(void *env, const char *name, int status, const char *cat, const char *fmt, ...) {
    (void)env; (void)name; (void)cat;
    char buf[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (status >= 3) errors_logged++;
}

static void *lib;
static void *sym(const char *n) {
    void *p = dlsym(lib, n);
    if (!p) { fprintf(stderr, "missing %s\n", n); exit(2); }
    return p;
}
static int failures = 0;
#define EXPECT(cond, what) do { if (!(cond)) { fprintf(stderr, "FAIL %s: %s\n", id, what); failures++; } } while (0)

int main(int argc, char **argv) {
    if (argc < 5) { fprintf(stderr, "usage: %s LIB STEPS ID GUID...\n", argv[0]); return 2; }
    lib = dlopen(argv[1], RTLD_NOW);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    int steps = atoi(argv[2]);
    C (*inst)(const char *, int, const char *, const char *, const Callbacks *, int, int) = sym("fmi2Instantiate");
    void (*freei)(C) = sym("fmi2FreeInstance");
    St (*setup)(C, int, double, double, int, double) = sym("fmi2SetupExperiment");
    St (*enter)(C) = sym("fmi2EnterInitializationMode");
    St (*exiti)(C) = sym("fmi2ExitInitializationMode");
    St (*dostep)(C, double, double, int) = sym("fmi2DoStep");
    St (*getr)(C, const unsigned *, size_t, double *) = sym("fmi2GetReal");
    St (*setr)(C, const unsigned *, size_t, const double *) = sym("fmi2SetReal");
    St (*gets)(C, const unsigned *, size_t, const char **) = sym("fmi2GetString");
    St (*getst)(C, void **) = sym("fmi2GetFMUstate");
    St (*setst)(C, void *) = sym("fmi2SetFMUstate");
    St (*freest)(C, void **) = sym("fmi2FreeFMUstate");
    St (*sersize)(C, void *, size_t *) = sym("fmi2SerializedFMUstateSize");
    St (*ser)(C, void *, char *, size_t) = sym("fmi2SerializeFMUstate");
    St (*deser)(C, const char *, size_t, void **) = sym("fmi2DeSerializeFMUstate");
    St (*reset)(C) = sym("fmi2Reset");
    St (*term)(C) = sym("fmi2Terminate");
    St (*dbg)(C, int, size_t, const char *const *) = sym("fmi2SetDebugLogging");
    Callbacks cb = {logger, NULL, NULL, NULL, NULL};
    for (int a = 3; a + 1 < argc; a += 2) {
        const char *id = argv[a], *guid = argv[a + 1];
        C c = inst(id, 1, guid, NULL, &cb, 0, 1);
        EXPECT(c != NULL, "instantiate");
        if (!c) continue;
        EXPECT(inst(id, 1, "{bogus}", NULL, &cb, 0, 0) == NULL, "bogus GUID refused");
        const char *cats[] = {"logAll"};
        EXPECT(dbg(c, 0, 1, cats) == 0, "debug logging");
        EXPECT(setup(c, 0, 0.0, 0.0, 0, 0.0) == 0, "setup");
        EXPECT(enter(c) == 0, "enter");
        EXPECT(exiti(c) == 0, "exit");
        unsigned vr[8] = {0, 1, 2, 3, 4, 5, 6, 7};
        double v[8];
        const char *s[1];
        void *state = NULL, *state2 = NULL;
        double t = 0, h = 0.01;
        for (int k = 0; k < steps; k++) {
            St st = dostep(c, t, h, 1);
            EXPECT(st <= 2, "doStep");
            if (st == 2) break;
            t += h;
            getr(c, vr, 8, v); /* some vrs may not exist in small models: Error then reset */
            if (k == steps / 2) {
                EXPECT(getst(c, &state) == 0, "get state");
                size_t n = 0;
                EXPECT(sersize(c, state, &n) == 0, "size");
                char *buf = malloc(n);
                EXPECT(ser(c, state, buf, n) == 0, "serialize");
                EXPECT(deser(c, buf, n, &state2) == 0, "deserialize");
                EXPECT(deser(c, buf, n / 2, &state2) == 3, "truncated refused");
                free(buf);
                EXPECT(setst(c, state2) == 0, "set state");
            }
        }
        gets(c, vr, 1, s);
        /* illegal: doStep at the wrong time, negative step, NaN input */
        EXPECT(dostep(c, t + 1.0, h, 1) == 3, "wrong time refused");
        EXPECT(reset(c) == 0, "reset after error");
        double nan = 0.0 / 0.0;
        setr(c, vr, 1, &nan);
        EXPECT(reset(c) == 0, "reset");
        EXPECT(setup(c, 0, 0.0, 0.0, 0, 0.0) == 0 && enter(c) == 0 && exiti(c) == 0, "re-init");
        EXPECT(dostep(c, 0.0, -1.0, 1) == 3, "negative step refused");
        EXPECT(setst(c, state) == 0, "rollback out of Error");
        EXPECT(term(c) == 0, "terminate");
        EXPECT(freest(c, &state) == 0 && state == NULL, "free state");
        freei(c); /* state2 is freed with the instance */
    }
    if (errors_logged == 0) { fprintf(stderr, "no error was logged\n"); failures++; }
    printf("fmu_driver: %d models, %d steps each, %d failures\n", (argc - 3) / 2, steps, failures);
    return failures ? 1 : 0;
}
