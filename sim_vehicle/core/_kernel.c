/* Compiled inner loop of the flight core: ASMC (paper Eq. 7) -> mixer -> rotors -> RK4 of the
 * rigid body (paper Eqs. 1-4) -> ground contact, for every vehicle of a group, for a number
 * of 2 ms steps with the wind held (the wind and battery updates stay in Python, between calls).
 *
 * A literal transcription of the scalar backend (asmc.py ASMC.compute, controller.py
 * tilt_from_accel, dynamics.py mix / forces / rk4 / ground_contact_scalar, group.py
 * VehicleGroup.run): the same IEEE operations in the same order, the same libm functions
 * (Python's math module calls them too), Python's min/max/clip/% semantics, and no FMA
 * contraction (-ffp-contract=off), so its results are bit for bit those of the Python code
 * (tests/sim_vehicle/core/test_flight_compiled.py). Only the rigid-body step of a vehicle
 * resting on the ground with its motors off is skipped, where it provably returns the same
 * resting state (see rests()).
 *
 * Layout (all float64, C-contiguous): S (12, n) state, W (4, n) rotor speeds, REF (11, n)
 * reference, CT (10, n) controller state (xi_x, xi_y, xi_z, xi_p, xi_t, xi_s, fp, fdp, ft,
 * fdt), G (n, 37) gains (ASMC._row), EN (n) motors enabled, H (n) on-ground hold, PACC (n)
 * sum of rotor speed cubes, WV (3, n) wind, K (21,) constants (see compiled.py).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

static inline double pmax(double a, double b) { return (b > a) ? b : a; } /* Python max(a, b) */
static inline double pmin(double a, double b) { return (b < a) ? b : a; } /* Python min(a, b) */
static inline double pclip(double x, double lo, double hi) {               /* backend._clip */
    return (x < lo) ? lo : ((x > hi) ? hi : x);
}

static double pymod(double vx, double wx) { /* Python float %, CPython's float_rem */
    double mod = fmod(vx, wx);
    if (mod) {
        if ((wx < 0) != (mod < 0)) mod += wx;
    } else {
        mod = copysign(0.0, wx);
    }
    return mod;
}

static inline double wrap_pi(double a) { return pymod(a + M_PI, 2.0 * M_PI) - M_PI; }

enum { K_G, K_INV_M, K_KDM, K_A1, K_A2, K_A3, K_B1, K_B2, K_C1, K_C2, K_C3, K_B, K_D, K_W2MAX,
       K_H, K_M, K_IXL, K_IYL, K_IZ, K_ALPHA, K_N };

typedef struct {
    double ax, ay, az, dp, dq, dr;
} Deriv;

static inline Deriv f(double vx, double vy, double vz, double ph, double th, double ps, double p,
                      double q, double r, double t1, double kdm, double kwx, double kwy,
                      double kwz, double a1, double a2, double a3, double bo1, double bo2,
                      double tp, double tq, double tr) {
    double sph = sin(ph), cph = cos(ph), sth = sin(th), cth = cos(th), sps = sin(ps),
           cps = cos(ps);
    double cs = cph * sth;
    Deriv d;
    d.ax = (cs * cps + sph * sps) * t1 - kdm * vx + kwx;
    d.ay = (cs * sps - sph * cps) * t1 - kdm * vy + kwy;
    d.az = cph * cth * t1 - kdm * vz - kwz;
    d.dp = q * (r * a1 - bo1) + tp;
    d.dq = p * (r * a2 + bo2) + tq;
    d.dr = p * q * a3 + tr;
    return d;
}

/* dynamics.rk4 then ground_contact_scalar; returns 1 when the vehicle is on the ground */
static int rk4_contact(double *s, double u1, double u2, double u3, double u4, double omr,
                       double wx, double wy, double wz, const double *K) {
    double x = s[0], y = s[1], z = s[2], vx = s[3], vy = s[4], vz = s[5], ph = s[6], th = s[7],
           ps = s[8], p = s[9], q = s[10], r = s[11];
    double h = K[K_H];
    double t1 = u1 * K[K_INV_M];
    double tp = K[K_C1] * u2, tq = K[K_C2] * u3, tr = K[K_C3] * u4;
    double kdm = K[K_KDM], g = K[K_G], a1 = K[K_A1], a2 = K[K_A2], a3 = K[K_A3];
    double bo1 = K[K_B1] * omr, bo2 = K[K_B2] * omr;
    double kwx = kdm * wx, kwy = kdm * wy, kwz = kdm * wz + g;
#define F(VX, VY, VZ, PH, TH, PS, P, Q, R) \
    f(VX, VY, VZ, PH, TH, PS, P, Q, R, t1, kdm, kwx, kwy, kwz, a1, a2, a3, bo1, bo2, tp, tq, tr)
    double h2 = 0.5 * h;
    Deriv d1 = F(vx, vy, vz, ph, th, ps, p, q, r);
    double vx2 = vx + h2 * d1.ax, vy2 = vy + h2 * d1.ay, vz2 = vz + h2 * d1.az;
    double p2 = p + h2 * d1.dp, q2 = q + h2 * d1.dq, r2 = r + h2 * d1.dr;
    Deriv d2 = F(vx2, vy2, vz2, ph + h2 * p, th + h2 * q, ps + h2 * r, p2, q2, r2);
    double vx3 = vx + h2 * d2.ax, vy3 = vy + h2 * d2.ay, vz3 = vz + h2 * d2.az;
    double p3 = p + h2 * d2.dp, q3 = q + h2 * d2.dq, r3 = r + h2 * d2.dr;
    Deriv d3 = F(vx3, vy3, vz3, ph + h2 * p2, th + h2 * q2, ps + h2 * r2, p3, q3, r3);
    double vx4 = vx + h * d3.ax, vy4 = vy + h * d3.ay, vz4 = vz + h * d3.az;
    double p4 = p + h * d3.dp, q4 = q + h * d3.dq, r4 = r + h * d3.dr;
    Deriv d4 = F(vx4, vy4, vz4, ph + h * p3, th + h * q3, ps + h * r3, p4, q4, r4);
#undef F
    double h6 = h / 6.0;
    double nz = z + h6 * (vz + 2.0 * (vz2 + vz3) + vz4);
    if (nz > 0.0) {
        s[0] = x + h6 * (vx + 2.0 * (vx2 + vx3) + vx4);
        s[1] = y + h6 * (vy + 2.0 * (vy2 + vy3) + vy4);
        s[2] = nz;
        s[3] = vx + h6 * (d1.ax + 2.0 * (d2.ax + d3.ax) + d4.ax);
        s[4] = vy + h6 * (d1.ay + 2.0 * (d2.ay + d3.ay) + d4.ay);
        s[5] = vz + h6 * (d1.az + 2.0 * (d2.az + d3.az) + d4.az);
        s[6] = ph + h6 * (p + 2.0 * (p2 + p3) + p4);
        s[7] = th + h6 * (q + 2.0 * (q2 + q3) + q4);
        s[8] = ps + h6 * (r + 2.0 * (r2 + r3) + r4);
        s[9] = p + h6 * (d1.dp + 2.0 * (d2.dp + d3.dp) + d4.dp);
        s[10] = q + h6 * (d1.dq + 2.0 * (d2.dq + d3.dq) + d4.dq);
        s[11] = r + h6 * (d1.dr + 2.0 * (d2.dr + d3.dr) + d4.dr);
        return 0;
    }
    /* an inelastic touchdown: previous x, y and yaw, level, at rest */
    for (int k = 2; k < 12; k++)
        if (k != 8) s[k] = 0.0;
    return 1;
}

/* A vehicle resting on the ground with its motors off whose rotors (spinning down) and the
 * vertical wind cannot lift it: every RK4 stage then has a downward acceleration, the step
 * ends below the ground and contact returns this very resting state, so the step is skipped. */
static inline int rests(const double *s, double en, double u1, double wz, const double *K) {
    if (en != 0.0) return 0;
    if (s[2] != 0.0 || s[3] != 0.0 || s[4] != 0.0 || s[5] != 0.0 || s[6] != 0.0 ||
        s[7] != 0.0 || s[9] != 0.0 || s[10] != 0.0 || s[11] != 0.0)
        return 0;
    if (signbit(s[2]) || signbit(s[3]) || signbit(s[4]) || signbit(s[5]) || signbit(s[6]) ||
        signbit(s[7]) || signbit(s[9]) || signbit(s[10]) || signbit(s[11]))
        return 0; /* not exactly the state contact writes */
    return u1 * K[K_INV_M] + K[K_KDM] * fabs(wz) < 0.5 * K[K_G];
}

/* asmc.py ASMC._filter */
static inline void cfilter(double *f, double *df, double cmd, const double *G, double *dd) {
    double m00 = G[33], m01 = G[34], m10 = G[35], m11 = G[36], w = G[32];
    double e = *f - cmd;
    double e2 = m00 * e + m01 * *df, df2 = m10 * e + m11 * *df;
    *f = cmd + e2;
    *df = df2;
    *dd = -2.0 * w * df2 - w * w * e2;
}

static inline double adapt(double xi, double h, double live, double gam, double s, double sig,
                           double xi0, double xim) {
    return pclip(xi + h * (live * gam * fabs(s) - sig * (xi - xi0)), xi0, xim);
}

/* asmc.py ASMC.compute for one vehicle; ct is its controller state (10 values) */
static void asmc(const double *s, const double *ref, double *ct, const double *G, double hold,
                 const double *K, double *u) {
    double h = K[K_H], m = K[K_M], g = K[K_G];
    double x = s[0], y = s[1], z = s[2], vx = s[3], vy = s[4], vz = s[5], ph = s[6], th = s[7],
           ps = s[8], dph = s[9], dth = s[10], dps = s[11];
    double xd = ref[0], yd = ref[1], zd = ref[2], vxd = ref[3], vyd = ref[4], vzd = ref[5],
           axd = ref[6], ayd = ref[7], azd = ref[8], psd = ref[9], dpsd = ref[10];
    double live = 1.0 - hold;
    double exy = G[28], ezm = G[29], eym = G[30], mt = G[31];
    const double *kxy = G, *kz = G + 7, *katt = G + 14, *kyaw = G + 21;
    double lam, xi0, gam, sig, mu, iphi, xim, xi;
    lam = kxy[0], xi0 = kxy[1], gam = kxy[2], sig = kxy[3], mu = kxy[4], iphi = kxy[5],
    xim = kxy[6];
    double ex = pclip(x - xd, -exy, exy), dex = vx - vxd;
    double sx = dex + lam * ex;
    ct[0] = xi = adapt(ct[0], h, live, gam, sx, sig, xi0, xim);
    double ax = axd - lam * dex - xi * ex - mu * tanh(sx * iphi);
    double ey = pclip(y - yd, -exy, exy), dey = vy - vyd;
    double sy = dey + lam * ey;
    ct[1] = xi = adapt(ct[1], h, live, gam, sy, sig, xi0, xim);
    double ay = ayd - lam * dey - xi * ey - mu * tanh(sy * iphi);
    /* z: thrust */
    lam = kz[0], xi0 = kz[1], gam = kz[2], sig = kz[3], mu = kz[4], iphi = kz[5], xim = kz[6];
    double ez = pclip(z - zd, -ezm, ezm), dez = vz - vzd;
    double sz = dez + lam * ez;
    ct[2] = xi = adapt(ct[2], h, live, gam, sz, sig, xi0, xim);
    double azc = azd - lam * dez - xi * ez;
    double rob = mu * tanh(sz * iphi);
    double tilt = pmax(cos(ph) * cos(th), 0.5);
    u[0] = pmax(m * (azc + g) / tilt - rob, 0.0);
    /* tilt set-points (controller.tilt_from_accel) through the command filter */
    double azt = azc - rob / m;
    double sps = sin(ps), cps = cos(ps);
    double up = pmax(azt + g, 0.1 * g);
    double tpm = sqrt(ax * ax + ay * ay + up * up);
    double phc = pclip(asin(pclip((ax * sps - ay * cps) / tpm, -1.0, 1.0)), -mt, mt);
    double thc = pclip(atan2(ax * cps + ay * sps, up), -mt, mt);
    double ddp, ddt;
    cfilter(&ct[6], &ct[7], phc, G, &ddp);
    cfilter(&ct[8], &ct[9], thc, G, &ddt);
    /* attitude */
    lam = katt[0], xi0 = katt[1], gam = katt[2], sig = katt[3], mu = katt[4], iphi = katt[5],
    xim = katt[6];
    double e = ph - ct[6], de = dph - ct[7];
    double sp = de + lam * e;
    ct[3] = xi = adapt(ct[3], h, live, gam, sp, sig, xi0, xim);
    u[1] = K[K_IXL] * (ddp - lam * de - xi * e) - mu * tanh(sp * iphi);
    e = th - ct[8], de = dth - ct[9];
    double st = de + lam * e;
    ct[4] = xi = adapt(ct[4], h, live, gam, st, sig, xi0, xim);
    u[2] = K[K_IYL] * (ddt - lam * de - xi * e) - mu * tanh(st * iphi);
    lam = kyaw[0], xi0 = kyaw[1], gam = kyaw[2], sig = kyaw[3], mu = kyaw[4], iphi = kyaw[5],
    xim = kyaw[6];
    e = pclip(wrap_pi(ps - psd), -eym, eym), de = dps - dpsd;
    double sy2 = de + lam * e;
    ct[5] = xi = adapt(ct[5], h, live, gam, sy2, sig, xi0, xim);
    u[3] = K[K_IZ] * (-lam * de - xi * e) - mu * tanh(sy2 * iphi);
}

/* dynamics.mix */
static void mix(const double *u, const double *K, double *w) {
    double b = K[K_B], d = K[K_D], w2max = K[K_W2MAX];
    double t = u[0] * (0.25 / b), r = u[1] * (0.5 / b), pt = u[2] * (0.5 / b),
           y = u[3] * (0.25 / d);
    double ar = fabs(r), ap = fabs(pt);
    double m = pmax(ar, ap);
    double sc = pmin(0.5 * w2max / pmax(m, 1e-9), 1.0);
    r = r * sc, pt = pt * sc, ar = ar * sc, ap = ap * sc, m = m * sc;
    t = pclip(t, m, w2max - m);
    y = pclip(y, -pmin(w2max - t - ap, t - ar), pmin(w2max - t - ar, t - ap));
    w[0] = sqrt(pclip(t - pt - y, 0.0, w2max));
    w[1] = sqrt(pclip(t - r + y, 0.0, w2max));
    w[2] = sqrt(pclip(t + pt - y, 0.0, w2max));
    w[3] = sqrt(pclip(t + r + y, 0.0, w2max));
}

static int get(PyObject *o, Py_buffer *b, Py_ssize_t want, const char *what) {
    if (PyObject_GetBuffer(o, b, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0)
        return -1;
    if (b->itemsize != 8 || !b->format || strcmp(b->format, "d") != 0 ||
        b->len != want * (Py_ssize_t)sizeof(double)) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd contiguous float64", what, want);
        PyBuffer_Release(b);
        return -1;
    }
    return 0;
}

static PyObject *run(PyObject *self, PyObject *args) {
    PyObject *o[11];
    Py_ssize_t n, steps;
    if (!PyArg_ParseTuple(args, "OOOOOOOOOOOnn", &o[0], &o[1], &o[2], &o[3], &o[4], &o[5], &o[6],
                          &o[7], &o[8], &o[9], &o[10], &n, &steps))
        return NULL;
    static const char *names[11] = {"S", "W", "REF", "CT", "G", "EN", "H", "PACC", "WV", "K", "?"};
    Py_ssize_t sizes[10] = {12 * n, 4 * n, 11 * n, 10 * n, 37 * n, n, n, n, 3 * n, K_N};
    Py_buffer b[10];
    int got = 0;
    for (; got < 10; got++)
        if (get(o[got], &b[got], sizes[got], names[got]) < 0) break;
    if (got < 10) {
        for (int k = 0; k < got; k++) PyBuffer_Release(&b[k]);
        return NULL;
    }
    (void)o[10];
    double *S = b[0].buf, *W = b[1].buf, *REF = b[2].buf, *CT = b[3].buf, *G = b[4].buf,
           *EN = b[5].buf, *H = b[6].buf, *PACC = b[7].buf, *WV = b[8].buf;
    const double *K = b[9].buf;
    double alpha = K[K_ALPHA];
    for (Py_ssize_t v = 0; v < n; v++) {
        double s[12], ref[11], ct[10], w[4], c[4], u[4];
        for (int k = 0; k < 12; k++) s[k] = S[k * n + v];
        for (int k = 0; k < 11; k++) ref[k] = REF[k * n + v];
        for (int k = 0; k < 10; k++) ct[k] = CT[k * n + v];
        for (int k = 0; k < 4; k++) w[k] = W[k * n + v];
        const double *gv = G + 37 * v;
        double en = EN[v], hold = H[v], pacc = PACC[v];
        double wx = WV[v], wy = WV[n + v], wz = WV[2 * n + v];
        double b_ = K[K_B], d_ = K[K_D];
        for (Py_ssize_t i = 0; i < steps; i++) {
            asmc(s, ref, ct, gv, hold, K, u);
            mix(u, K, c);
            if (alpha != 0.0) {
                for (int k = 0; k < 4; k++) w[k] = c[k] * en + (w[k] - c[k] * en) * alpha;
            } else {
                for (int k = 0; k < 4; k++) w[k] = c[k] * en;
            }
            double s1 = w[0] * w[0], s2 = w[1] * w[1], s3 = w[2] * w[2], s4 = w[3] * w[3];
            double u1 = b_ * (s1 + s2 + s3 + s4), u2 = b_ * (s4 - s2), u3 = b_ * (s3 - s1),
                   u4 = d_ * (s2 + s4 - s1 - s3), omr = -w[0] + w[1] - w[2] + w[3];
            int grounded;
            if (rests(s, en, u1, wz, K))
                grounded = 1;
            else
                grounded = rk4_contact(s, u1, u2, u3, u4, omr, wx, wy, wz, K);
            hold = grounded ? 1.0 : 0.0;
            pacc = pacc + (w[0] * w[0] * w[0] + w[1] * w[1] * w[1] + w[2] * w[2] * w[2] +
                           w[3] * w[3] * w[3]);
        }
        for (int k = 0; k < 12; k++) S[k * n + v] = s[k];
        for (int k = 0; k < 10; k++) CT[k * n + v] = ct[k];
        for (int k = 0; k < 4; k++) W[k * n + v] = w[k];
        H[v] = hold;
        PACC[v] = pacc;
    }
    for (int k = 0; k < 10; k++) PyBuffer_Release(&b[k]);
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"run", run, METH_VARARGS,
     "run(S, W, REF, CT, G, EN, H, PACC, WV, K, None, n, steps): advance n vehicles by steps "
     "physics steps with the wind held (see the module source for the layout)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_kernel",
                                    "Compiled flight-core step (see _kernel.c).", -1, methods};

PyMODINIT_FUNC PyInit__kernel(void) { return PyModule_Create(&module); }
