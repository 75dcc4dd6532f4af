/* A hostile FMU for master/tests/robust_abort.rs: output y = time; fmi2DoStep calls abort()
 * once the time reaches 0.5 s. Every other fmi2 function is a stub returning fmi2OK. */
#include <stdlib.h>
#include <stddef.h>
static double t = 0;
static int token;
const char *fmi2GetTypesPlatform(void) { return "default"; }
const char *fmi2GetVersion(void) { return "2.0"; }
void *fmi2Instantiate() { t = 0; return &token; }
void fmi2FreeInstance() {}
int fmi2SetupExperiment(void *c, int td, double tol, double start) { (void)c; (void)td; (void)tol; t = start; return 0; }
int fmi2GetReal(void *c, const unsigned *vr, size_t n, double *v) { (void)c; (void)vr; for (size_t i = 0; i < n; i++) v[i] = t; return 0; }
int fmi2DoStep(void *c, double tc, double h) { (void)c; if (tc >= 0.5 - 1e-9) abort(); t = tc + h; return 0; }
#define STUB(name) int name() { return 0; }
STUB(fmi2SetDebugLogging) STUB(fmi2EnterInitializationMode) STUB(fmi2ExitInitializationMode)
STUB(fmi2Terminate) STUB(fmi2Reset) STUB(fmi2GetInteger) STUB(fmi2GetBoolean) STUB(fmi2GetString)
STUB(fmi2SetReal) STUB(fmi2SetInteger) STUB(fmi2SetBoolean) STUB(fmi2SetString)
STUB(fmi2GetFMUstate) STUB(fmi2SetFMUstate) STUB(fmi2FreeFMUstate) STUB(fmi2SerializedFMUstateSize)
STUB(fmi2SerializeFMUstate) STUB(fmi2DeSerializeFMUstate) STUB(fmi2GetDirectionalDerivative)
STUB(fmi2SetRealInputDerivatives) STUB(fmi2GetRealOutputDerivatives) STUB(fmi2CancelStep)
STUB(fmi2GetStatus) STUB(fmi2GetRealStatus) STUB(fmi2GetIntegerStatus) STUB(fmi2GetBooleanStatus)
STUB(fmi2GetStringStatus)
