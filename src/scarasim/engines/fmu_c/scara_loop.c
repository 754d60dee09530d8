/* The closed loop of scarasim's sim/kernel.py, block for block, in C (written by scarasim).

   Every number comes from the parameter vector P that kernel.pack(robot) fills; its offsets
   (P_*, D_*) are #defined in scara_config.h, generated from kernel.py's own constants.  The
   functions below mirror kernel.py's `thrust_force`, `control`, `drive` and `rhs_sides`
   statement for statement, in the same order of operations, so that the two agree to
   rounding (tests/test_fmu.py compares them at random states to 1e-12 relative).  Only the
   reference differs: here it is the FMU's inputs, a quintic or a step (loop_reference).

   State x (NX): [q1 q2 q3 | qd1 qd2 qd3 | i1 i2 i3 | z1 z2 z3]. */

#include <math.h>
#include "scara_config.h"

static double thrust_force(const double *x, const double *P)
{
    /* drilling thrust on the quill (N, negative), 0 above the plate */
    if (x[2] <= P[P_SURF]) return 0.0;
    return -(P[P_F0] + P[P_FC] * fmax(x[5], 0.0));
}

/* PD (or PID) law plus feed-forward, clamped at the supply voltage; the anti-windup rule on
   the integral.  Writes V clamped, dz/dt and u unclamped. */
static void control(double e, double ed, double z, double v_ff, const double *P, int j,
                    double *v_out, double *dz_out, double *u_out)
{
    int o = P_DRIVE + j * P_STRIDE;
    double u = P[o + D_KP] * e + P[o + D_KD] * ed + P[o + D_KI] * z + v_ff;
    double vs = P[o + D_VS];
    double v = u;
    double dz = e;
    if (v > vs) v = vs;
    else if (v < -vs) v = -vs;
    if (v != u && P[o + D_KI] > 0.0) {
        if (P[o + D_AW] == AW_CLAMPING) {
            if (e * u > 0.0) dz = 0.0; /* integrating would push deeper into saturation */
        } else if (P[o + D_AW] == AW_BACKCALC) {
            dz = e + P[o + D_KB] * (v - u) / P[o + D_KI];
        }
    }
    *v_out = v;
    *dz_out = dz;
    *u_out = u;
}

/* Block chain of driven joint j: reference (r, rd) -> PD(+I, feed-forward) -> clamp -> motor
   -> transmission.  out = (di/dt, dz/dt, generalized force Q_j, clamped V, unclamped u). */
static void drive(double r, double rd, const double *x, double f_thrust, const double *P,
                  int j, double out[5])
{
    int o = P_DRIVE + j * P_STRIDE;
    double v_ff = P[o + D_VFF];
    double v, dz, u, w, i;
    if (j == 2 && P[P_FFT] != 0.0) v_ff -= P[o + D_RFF] * f_thrust;
    control(r - x[j], rd - x[3 + j], x[9 + j], v_ff, P, j, &v, &dz, &u);
    w = x[3 + j];
    i = x[6 + j];
    out[0] = (v - P[o + D_R] * i - P[o + D_KEK] * w) * P[o + D_INVL]; /* motor (45-46) */
    out[1] = dz;
    out[2] = P[o + D_KETAKT] * i - P[o + D_BK2] * w + P[o + D_FEXT]; /* transmission */
    out[3] = v;
    out[4] = u;
}

/* dx/dt of the closed loop at state x for the reference (r, rd) of the three driven joints;
   the drives' clamped voltages into V and unclamped demands into U. */
void loop_rhs(const double r[3], const double rd[3], const double *x, const double *P,
              double *dx, double V[3], double U[3])
{
    double f_thrust = thrust_force(x, P);
    double Q[3], d[5];
    double s2, c2, h, w1, w2, a, b, c, dd, e, f, r0, r1, r2;
    double A00, A01, A02, A11, A12, A22, inv;
    int j;
    for (j = 0; j < 3; j++) {
        drive(r[j], rd[j], x, f_thrust, P, j, d);
        dx[6 + j] = d[0];
        dx[9 + j] = d[1];
        Q[j] = d[2];
        V[j] = d[3];
        U[j] = d[4];
    }
    Q[2] += f_thrust;
    s2 = sin(x[1]);
    c2 = cos(x[1]);
    h = P[P_H] * s2;
    w1 = x[3];
    w2 = x[4];
    /* M qdd = Q - bias (eq. 42-44), M symmetric: solve by its adjugate */
    a = P[P_M11_0] + P[P_M11_C] * c2;
    b = P[P_M12_0] + P[P_H] * c2;
    c = P[P_M13];
    dd = P[P_M22];
    e = P[P_M13];
    f = P[P_M33];
    r0 = Q[0] + 2.0 * h * w1 * w2 + h * w2 * w2;
    r1 = Q[1] - h * w1 * w1;
    r2 = Q[2] + P[P_G3];
    A00 = dd * f - e * e;
    A01 = c * e - b * f;
    A02 = b * e - c * dd;
    A11 = a * f - c * c;
    A12 = b * c - a * e;
    A22 = a * dd - b * b;
    inv = 1.0 / (a * A00 + b * A01 + c * A02);
    dx[0] = w1;
    dx[1] = w2;
    dx[2] = x[5];
    dx[3] = (A00 * r0 + A01 * r1 + A02 * r2) * inv;
    dx[4] = (A01 * r0 + A11 * r1 + A12 * r2) * inv;
    dx[5] = (A02 * r0 + A12 * r1 + A22 * r2) * inv;
}

/* Reference of joint j on the quintic from q0 to q1 over T (kernel.ref_joint's Horner on the
   coefficients of motion/reference.quintic), held before 0 and after T. */
static void quintic_joint(double t, double q0, double q1, double T, double *p_out,
                          double *dp_out)
{
    double d = q1 - q0;
    double cf[6];
    double tau = t, p = 0.0, dp = 0.0;
    int hold = 0, n;
    cf[0] = q0;
    cf[1] = 0.0;
    cf[2] = 0.0;
    cf[3] = 10.0 * d / pow(T, 3.0);
    cf[4] = -15.0 * d / pow(T, 4.0);
    cf[5] = 6.0 * d / pow(T, 5.0);
    if (t <= 0.0) {
        tau = 0.0;
        hold = t < 0.0;
    } else if (t >= T) {
        tau = T;
        hold = t > T;
    }
    for (n = 5; n > 0; n--) {
        p = p * tau + cf[n];
        dp = dp * tau + n * cf[n];
    }
    *p_out = p * tau + cf[0];
    *dp_out = hold ? 0.0 : dp;
}

/* Reference (r, rd) of all four joints at t: mode REF_INPUTS reads the inputs (q1_ref..q4_ref,
   qd1_ref..qd4_ref), REF_QUINTIC the quintic q0 -> q1 over t_move, REF_STEP holds q1 from
   t = 0 on.  par = (q0_1..q0_4, q1_1..q1_4, t_move). */
void loop_reference(int mode, double t, const double *par, const double *inputs,
                    double r[4], double rd[4])
{
    int j;
    for (j = 0; j < 4; j++) {
        if (mode == REF_INPUTS) {
            r[j] = inputs[j];
            rd[j] = inputs[4 + j];
        } else if (mode == REF_QUINTIC) {
            quintic_joint(t, par[j], par[4 + j], par[8], &r[j], &rd[j]);
        } else {
            r[j] = par[4 + j];
            rd[j] = 0.0;
        }
    }
}

/* Tool position (eq. 5): x = L1 c1 + L2 c12, y = L1 s1 + L2 s12, z = d1 - d3 - d4;
   geom = (L1, L2, d1, d4). */
void loop_tool(const double *q, const double *geom, double out[3])
{
    out[0] = geom[0] * cos(q[0]) + geom[1] * cos(q[0] + q[1]);
    out[1] = geom[0] * sin(q[0]) + geom[1] * sin(q[0] + q[1]);
    out[2] = geom[2] - q[2] - geom[3];
}

/* For tests and other hosts: the reference at t, then loop_rhs; V (3) may be NULL. */
SCARA_EXPORT void scarasim_rhs(double t, const double *x, const double *P, const double *par,
                               int mode, const double *inputs, double *dx, double *V)
{
    double r[4], rd[4], Vl[3], U[3];
    loop_reference(mode, t, par, inputs, r, rd);
    loop_rhs(r, rd, x, P, dx, Vl, U);
    if (V) {
        V[0] = Vl[0];
        V[1] = Vl[1];
        V[2] = Vl[2];
    }
}
