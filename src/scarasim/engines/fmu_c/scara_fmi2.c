/* FMI 2.0 model exchange and co-simulation interface around scara_loop.c (written by scarasim).

   One array r[NR] holds every Real variable at its value reference (layout: scara_config.h,
   generated with modelDescription.xml); the Integer `reference` picks the joint reference.
   Co-simulation steps the same right-hand side with the classic 4-stage Runge-Kutta method at
   a fixed internal step (parameter cs_step, shortened to land on the communication points);
   the inputs are held over a communication step. */

#include <math.h>
#include <stdio.h>
#include <string.h>
#include "fmi2Functions.h"
#include "scara_config.h"

void loop_rhs(const double r[3], const double rd[3], const double *x, const double *P,
              double *dx, double V[3], double U[3]);
void loop_reference(int mode, double t, const double *par, const double *inputs,
                    double r[4], double rd[4]);
void loop_tool(const double *q, const double *geom, double out[3]);

typedef struct {
    double r[NR];
    int reference;
    double time;
    double U[3];
    int dirty;
    int kind; /* fmi2ModelExchange or fmi2CoSimulation */
    fmi2CallbackFunctions cb;
    char name[128];
} Instance;

static void logmsg(Instance *m, fmi2Status status, const char *msg)
{
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, status, "log", msg);
}

/* derivatives and outputs from the state, time, inputs and parameters */
static void update(Instance *m)
{
    double *r = m->r;
    double ref[4], refd[4], q[3];
    int j;
    if (!m->dirty) return;
    for (j = 0; j < 3; j++) { /* the calculated parameter 1/L of kernel.pack */
        int o = VR_P + P_DRIVE + j * P_STRIDE;
        r[o + D_INVL] = 1.0 / r[o + D_L];
    }
    loop_reference(m->reference, m->time, r + VR_REFPAR, r + VR_IN, ref, refd);
    loop_rhs(ref, refd, r + VR_X, r + VR_P, r + VR_DX, r + VR_V, m->U);
    r[VR_Q4] = ref[3];
    r[VR_QD4] = refd[3];
    q[0] = r[VR_X];
    q[1] = r[VR_X + 1];
    q[2] = r[VR_X + 2];
    loop_tool(q, r + VR_GEOM, r + VR_TOOL);
    m->dirty = 0;
}

static void start_state(Instance *m)
{
    int k;
    for (k = 0; k < NX; k++) m->r[VR_X + k] = k < 3 ? m->r[VR_REFPAR + k] : 0.0;
    m->dirty = 1;
}

/* ---------------------------------------------------------------- common functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                               const fmi2String cats[])
{
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type kind, fmi2String guid,
                              fmi2String location, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging)
{
    Instance *m;
    static const double start[NR] = START_VALUES;
    (void)location; (void)visible; (void)logging;
    if (!cb || !cb->allocateMemory || !guid || strcmp(guid, MODEL_GUID) != 0) {
        if (cb && cb->logger)
            cb->logger(cb->componentEnvironment, name, fmi2Error, "error",
                       "fmi2Instantiate: wrong GUID (this binary belongs to another "
                       "modelDescription.xml) or no allocateMemory callback");
        return NULL;
    }
    m = (Instance *)cb->allocateMemory(1, sizeof(Instance));
    if (!m) return NULL;
    memcpy(m->r, start, sizeof m->r);
    m->reference = REFERENCE_START;
    m->kind = kind;
    m->cb = *cb;
    snprintf(m->name, sizeof m->name, "%s", name ? name : "scarasim");
    m->time = 0.0;
    start_state(m);
    return m;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *m = (Instance *)c;
    if (m) m->cb.freeMemory(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol,
                               fmi2Real t0, fmi2Boolean stop_defined, fmi2Real t_stop)
{
    Instance *m = (Instance *)c;
    (void)tol_defined; (void)tol; (void)stop_defined; (void)t_stop;
    m->time = t0;
    m->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *m = (Instance *)c;
    if (m->reference < REF_INPUTS || m->reference > REF_STEP) {
        logmsg(m, fmi2Error, "parameter reference must be 0 (inputs), 1 (quintic) or 2 (step)");
        return fmi2Error;
    }
    if (m->reference == REF_QUINTIC && !(m->r[VR_REFPAR + 8] > 0.0)) {
        logmsg(m, fmi2Error, "parameter t_move must be > 0 s");
        return fmi2Error;
    }
    start_state(m); /* the robot starts at rest at q0 */
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *m = (Instance *)c;
    static const double start[NR] = START_VALUES;
    memcpy(m->r, start, sizeof m->r);
    m->reference = REFERENCE_START;
    m->time = 0.0;
    start_state(m);
    return fmi2OK;
}

/* 1 if every value reference is below `limit` */
static int refs_ok(const fmi2ValueReference vr[], size_t n, fmi2ValueReference limit)
{
    size_t k;
    for (k = 0; k < n; k++)
        if (vr[k] >= limit) return 0;
    return 1;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[])
{
    Instance *m = (Instance *)c;
    size_t k;
    if (!refs_ok(vr, n, NR)) return fmi2Error;
    update(m);
    for (k = 0; k < n; k++) value[k] = m->r[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[])
{
    Instance *m = (Instance *)c;
    size_t k;
    if (!refs_ok(vr, n, NR)) return fmi2Error;
    for (k = 0; k < n; k++) m->r[vr[k]] = value[k];
    m->dirty = 1;
    return fmi2OK;
}

/* one Integer, `reference`, at value reference VI_REFERENCE = 0 */
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer value[])
{
    Instance *m = (Instance *)c;
    size_t k;
    if (!refs_ok(vr, n, VI_REFERENCE + 1)) return fmi2Error;
    for (k = 0; k < n; k++) value[k] = m->reference;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer value[])
{
    Instance *m = (Instance *)c;
    size_t k;
    if (!refs_ok(vr, n, VI_REFERENCE + 1)) return fmi2Error;
    for (k = 0; k < n; k++) m->reference = value[k];
    m->dirty = 1;
    return fmi2OK;
}

/* no Boolean or String variables */
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean value[])
{ (void)c; (void)vr; (void)value; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean value[])
{ (void)c; (void)vr; (void)value; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String value[])
{ (void)c; (void)vr; (void)value; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String value[])
{ (void)c; (void)vr; (void)value; return n ? fmi2Error : fmi2OK; }

/* canGetAndSetFMUstate and providesDirectionalDerivative are false */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{ (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{ (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{ (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{ (void)c; (void)s; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{ (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s)
{ (void)c; (void)b; (void)n; (void)s; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[])
{ (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error; }

/* ---------------------------------------------------------------- model exchange */

fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    /* the clamps' corners are kinks of a continuous right-hand side: nothing to update */
    (void)c;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set_prior,
                                       fmi2Boolean *enter_event, fmi2Boolean *terminate)
{
    (void)c; (void)no_set_prior;
    *enter_event = fmi2False;
    *terminate = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t)
{
    Instance *m = (Instance *)c;
    m->time = t;
    m->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n)
{
    Instance *m = (Instance *)c;
    if (n != NX) return fmi2Error;
    memcpy(m->r + VR_X, x, NX * sizeof(double));
    m->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n)
{
    Instance *m = (Instance *)c;
    if (n != NX) return fmi2Error;
    update(m);
    memcpy(dx, m->r + VR_DX, NX * sizeof(double));
    return fmi2OK;
}

/* the clamps (u - Vs, u + Vs per drive), then the plate surface and the quill's feed
   direction (the thrust's kinks; constant without a plate) */
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real g[], size_t n)
{
    Instance *m = (Instance *)c;
    const double *P = m->r + VR_P;
    double surf = P[P_SURF];
    int j;
    if (n != N_EVENTS) return fmi2Error;
    update(m);
    for (j = 0; j < 3; j++) {
        double vs = P[P_DRIVE + j * P_STRIDE + D_VS];
        g[2 * j] = m->U[j] - vs;
        g[2 * j + 1] = m->U[j] + vs;
    }
    g[6] = isfinite(surf) ? m->r[VR_X + 2] - surf : -1.0;
    g[7] = isfinite(surf) ? m->r[VR_X + 5] : 1.0;
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    Instance *m = (Instance *)c;
    if (n != NX) return fmi2Error;
    memcpy(x, m->r + VR_X, NX * sizeof(double));
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    size_t k;
    (void)c;
    for (k = 0; k < n; k++) x[k] = 1.0;
    return fmi2OK;
}

/* ---------------------------------------------------------------- co-simulation */

static void derivatives_at(Instance *m, double t, const double *x, double *dx)
{
    m->time = t;
    memcpy(m->r + VR_X, x, NX * sizeof(double));
    m->dirty = 1;
    update(m);
    memcpy(dx, m->r + VR_DX, NX * sizeof(double));
}

static void rk4_step(Instance *m, double t, double h, double *x)
{
    double k1[NX], k2[NX], k3[NX], k4[NX], xs[NX];
    int i;
    derivatives_at(m, t, x, k1);
    for (i = 0; i < NX; i++) xs[i] = x[i] + 0.5 * h * k1[i];
    derivatives_at(m, t + 0.5 * h, xs, k2);
    for (i = 0; i < NX; i++) xs[i] = x[i] + 0.5 * h * k2[i];
    derivatives_at(m, t + 0.5 * h, xs, k3);
    for (i = 0; i < NX; i++) xs[i] = x[i] + h * k3[i];
    derivatives_at(m, t + h, xs, k4);
    for (i = 0; i < NX; i++) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior)
{
    Instance *m = (Instance *)c;
    double x[NX];
    double hi = m->r[VR_CS_STEP];
    long n, k;
    (void)no_set_prior;
    if (!(hi > 0.0) || !(h >= 0.0)) {
        logmsg(m, fmi2Error, "fmi2DoStep: cs_step and the communication step must be > 0");
        return fmi2Error;
    }
    n = (long)ceil(h / hi - 1e-9);
    if (n < 1) n = 1;
    memcpy(x, m->r + VR_X, NX * sizeof(double));
    for (k = 0; k < n; k++) rk4_step(m, t + k * (h / n), h / n, x);
    for (k = 0; k < NX; k++) {
        if (!isfinite(x[k])) {
            logmsg(m, fmi2Error, "fmi2DoStep: the state is no longer finite (diverged)");
            return fmi2Error;
        }
    }
    m->time = t + h;
    memcpy(m->r + VR_X, x, NX * sizeof(double));
    m->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[],
                                       const fmi2Real value[])
{ (void)c; (void)vr; (void)n; (void)order; (void)value; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real value[])
{ (void)c; (void)vr; (void)n; (void)order; (void)value; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{ (void)c; (void)s; (void)value; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{ (void)c; (void)s; (void)value; return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{ (void)c; (void)s; (void)value; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{ (void)c; (void)s; (void)value; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{ (void)c; (void)s; (void)value; return fmi2Discard; }
