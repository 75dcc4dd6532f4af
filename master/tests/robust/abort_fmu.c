/* A hostile FMU for master/tests/robust_abort.rs: output y = time; fmi2DoStep misbehaves once
 * the time reaches 0.5 s, in the way the macro it is compiled with says:
 *   (none)        abort()                      -> SIGABRT
 *   HOSTILE_SEGV  a write through a null pointer -> SIGSEGV
 *   HOSTILE_HANG  loops forever                 -> killed by --timeout
 *   HOSTILE_EXIT  exit(3) from inside the step   -> the process ends with status 3
 *   HOSTILE_CTOR  abort() in the library's constructor, at dlopen (while loading)
 * HOSTILE_AT=T moves the time from 0.5 s to T (1e9: a well-behaved FMU).
 * Every other fmi2 function is a stub returning fmi2OK. */
#include <stdlib.h>
#include <stddef.h>
static double t = 0;
static int token;
#ifdef HOSTILE_CTOR
__attribute__((constructor)) static void refuse_to_load(void) { abort(); }
#endif
/* Read through a volatile pointer: a literal null dereference is undefined behaviour that
 * gcc deletes, together with the path leading to it. */
static int *volatile nowhere = NULL;
static void misbehave(void) {
#if defined(HOSTILE_SEGV)
    *nowhere = 1;
#elif defined(HOSTILE_HANG)
    volatile unsigned long spin = 0;
    for (;;) spin++;
#elif defined(HOSTILE_EXIT)
    exit(3);
#else
    abort();
#endif
}
const char *fmi2GetTypesPlatform(void) { return "default"; }
const char *fmi2GetVersion(void) { return "2.0"; }
void *fmi2Instantiate() { t = 0; return &token; }
void fmi2FreeInstance() {}
int fmi2SetupExperiment(void *c, int td, double tol, double start) { (void)c; (void)td; (void)tol; t = start; return 0; }
int fmi2GetReal(void *c, const unsigned *vr, size_t n, double *v) { (void)c; (void)vr; for (size_t i = 0; i < n; i++) v[i] = t; return 0; }
#ifndef HOSTILE_AT
#define HOSTILE_AT 0.5
#endif
int fmi2DoStep(void *c, double tc, double h) { (void)c; if (tc >= HOSTILE_AT - 1e-9) misbehave(); t = tc + h; return 0; }
#define STUB(name) int name() { return 0; }
STUB(fmi2SetDebugLogging) STUB(fmi2EnterInitializationMode) STUB(fmi2ExitInitializationMode)
STUB(fmi2Terminate) STUB(fmi2Reset) STUB(fmi2GetInteger) STUB(fmi2GetBoolean) STUB(fmi2GetString)
STUB(fmi2SetReal) STUB(fmi2SetInteger) STUB(fmi2SetBoolean) STUB(fmi2SetString)
STUB(fmi2GetFMUstate) STUB(fmi2SetFMUstate) STUB(fmi2FreeFMUstate) STUB(fmi2SerializedFMUstateSize)
STUB(fmi2SerializeFMUstate) STUB(fmi2DeSerializeFMUstate) STUB(fmi2GetDirectionalDerivative)
STUB(fmi2SetRealInputDerivatives) STUB(fmi2GetRealOutputDerivatives) STUB(fmi2CancelStep)
STUB(fmi2GetStatus) STUB(fmi2GetRealStatus) STUB(fmi2GetIntegerStatus) STUB(fmi2GetBooleanStatus)
STUB(fmi2GetStringStatus)
