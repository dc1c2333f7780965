/* A tiny, deliberately faulty FMI 2.0 co-simulation FMU for capsimo's tests.
 *
 * A trivial vehicle: speed follows the demand with a 1 s lag, traction force
 * = mass x acceleration + a constant drag, fuel flow proportional to the
 * positive traction power. Its Integer parameter `fault` picks a failure of
 * fmi2DoStep once the step start t >= `fault_time` (s):
 *   0 none, 1 segfault (write through NULL), 2 abort(), 3 endless loop,
 *   4 NaN outputs, 5 exit(3).
 * Plain C with its own fmi2 typedefs: it is foreign code, nothing of capsimo's. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef int fmi2Status; /* 0 OK, 3 Error */
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;

#define EXPORT __attribute__((visibility("default")))
#define N_REAL 23
enum { V_DEM = 8, SOC0 = 9, T0 = 10, V0 = 11, SOC = 12, DSOC = 13, T = 14,
       DT = 15, GEAR = 16, FUEL = 17, V = 18, F = 19, TAU = 20, OMEGA = 21,
       FAULT_TIME = 22 };

typedef struct {
    fmi2Real r[N_REAL];
    fmi2Integer fault;
} Model;

static const double MASS_KG = 1200.0, DRAG_N = 150.0, TAU_S = 1.0;
/* kg/s of fuel per W of traction power (25 % efficiency, 42.6 MJ/kg). */
static const double FUEL_PER_W = 1.0 / (0.25 * 42.6e6);

static void defaults(Model *m) {
    memset(m, 0, sizeof *m);
    m->r[SOC0] = 0.5;
    m->r[T0] = 90.0;
    m->r[FAULT_TIME] = 1e300;
    m->r[7] = -1.0; /* gear_hold */
}

static void outputs(Model *m, double a) {
    double v = m->r[V];
    m->r[F] = MASS_KG * a + (v > 0.0 ? DRAG_N : 0.0) + m->r[3];
    m->r[FUEL] = m->r[F] * v > 0.0 ? m->r[F] * v * FUEL_PER_W : 0.0;
    m->r[GEAR] = v > 0.1 ? 1.0 : 0.0;
    m->r[OMEGA] = v / 0.3 * 4.0;
    m->r[TAU] = m->r[F] * 0.3 / 4.0;
    m->r[DSOC] = m->r[5];
    m->r[DT] = m->r[6];
}

EXPORT fmi2Component fmi2Instantiate(const char *name, int type, const char *guid,
                                     const char *resources, const void *callbacks,
                                     fmi2Boolean visible, fmi2Boolean logging) {
    (void)name; (void)type; (void)guid; (void)resources; (void)callbacks;
    (void)visible; (void)logging;
    Model *m = malloc(sizeof *m);
    if (m) defaults(m);
    return m;
}

EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined,
                                      fmi2Real tol, fmi2Real start,
                                      fmi2Boolean stop_defined, fmi2Real stop) {
    (void)c; (void)tol_defined; (void)tol; (void)start; (void)stop_defined; (void)stop;
    return 0;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return 0; }

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Model *m = c;
    m->r[SOC] = m->r[SOC0];
    m->r[T] = m->r[T0];
    m->r[V] = m->r[V0];
    outputs(m, 0.0);
    return 0;
}

EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    Model *m = c;
    fmi2Integer fault = m->fault;
    double fault_time = m->r[FAULT_TIME];
    defaults(m);
    m->fault = fault;
    m->r[FAULT_TIME] = fault_time;
    return 0;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference *vr, size_t n,
                              const fmi2Real *value) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REAL) return 3;
        m->r[vr[i]] = value[i];
    }
    return 0;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference *vr, size_t n,
                              fmi2Real *value) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REAL) return 3;
        value[i] = m->r[vr[i]];
    }
    return 0;
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference *vr, size_t n,
                                 const fmi2Integer *value) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0) return 3;
        m->fault = value[i];
    }
    return 0;
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference *vr, size_t n,
                                 fmi2Integer *value) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0) return 3;
        value[i] = m->fault;
    }
    return 0;
}

EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference *vr, size_t n,
                                 const fmi2Boolean *value) {
    (void)c; (void)vr; (void)value;
    return n == 0 ? 0 : 3;
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference *vr, size_t n,
                                 fmi2Boolean *value) {
    (void)c; (void)vr; (void)value;
    return n == 0 ? 0 : 3;
}

static void fail(Model *m) {
    switch (m->fault) {
    case 1: {
        volatile int *volatile nowhere = NULL;
        *nowhere = 42;
        break;
    }
    case 2:
        abort();
    case 3: {
        volatile int spin = 1;
        while (spin) {
        }
        break;
    }
    case 5:
        exit(3);
    default:
        break;
    }
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    (void)no_prior;
    Model *m = c;
    if (t >= m->r[FAULT_TIME]) fail(m);
    double k = h / TAU_S < 1.0 ? h / TAU_S : 1.0;
    double v0 = m->r[V];
    m->r[V] = v0 + (m->r[V_DEM] - v0) * k;
    outputs(m, (m->r[V] - v0) / h);
    m->r[SOC] += m->r[DSOC] * h;
    m->r[T] += m->r[DT] * h;
    if (m->fault == 4 && t >= m->r[FAULT_TIME]) m->r[FUEL] = NAN;
    return 0;
}
