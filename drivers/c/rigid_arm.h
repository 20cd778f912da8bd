/*
 * rigid_arm.h: the example drivers' "hardware": the paper's two links made rigid (link 2 a
 * uniform rod with the tip mass, no flexible modes: w_E = 0) pressing on a compliant
 * spring-damper wall, integrated with semi-implicit Euler in substeps. A mock of a real drive
 * for drivers/c and drivers/cpp, not the emulator's physics (the same arm as drivers/python).
 */
#ifndef RIGID_ARM_H
#define RIGID_ARM_H

#include <math.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

typedef struct {
    double l1, l2, j1, mh, jh, m2, lc2, i2;  /* lengths m, inertias kg m^2, masses kg */
    double a, b, c;                          /* the wall a x + b y = c, a^2 + b^2 = 1 */
    double th[2], dth[2];                    /* joint angles rad, rates rad/s */
    double f_n;                              /* wall force on the tip, N (> 0 pressing) */
} rigid_arm_t;

#define RIGID_ARM_K_N_PER_M 1.0e5   /* wall stiffness: 0.1 mm at 10 N */
#define RIGID_ARM_D_N_S_PER_M 1500.0
#define RIGID_ARM_SUBSTEPS 10

/* The default scenario's arm, on the wall `surface` (normalised a, b, c) at joint 1 = theta1. */
static inline void rigid_arm_init(rigid_arm_t *r, const double surface[3], double theta1) {
    const double rho = 0.17, m_tip = 0.2;
    r->l1 = 0.45; r->l2 = 0.38; r->j1 = 0.3; r->mh = 0.2; r->jh = 0.05;
    double rod = rho * r->l2;
    r->m2 = rod + m_tip;
    r->lc2 = (rod * r->l2 / 2 + m_tip * r->l2) / r->m2;
    r->i2 = rod * r->l2 * r->l2 / 3 + m_tip * r->l2 * r->l2 + r->jh;
    r->a = surface[0]; r->b = surface[1]; r->c = surface[2];
    /* on the wall at theta1: the branch of the closed form for Psi */
    double arg = (r->c - r->l1 * (r->a * cos(theta1) + r->b * sin(theta1))) / r->l2;
    arg = arg < -1 ? -1 : (arg > 1 ? 1 : arg);
    double phi = M_PI - asin(arg) - atan2(r->a, r->b);
    r->th[0] = theta1; r->th[1] = phi - theta1;
    r->dth[0] = r->dth[1] = 0;
    r->f_n = 0;
}

/* Integrate dt seconds under the (already saturated) torques tau. */
static inline void rigid_arm_step(rigid_arm_t *r, const double tau[2], double dt) {
    double h = dt / RIGID_ARM_SUBSTEPS;
    for (int s = 0; s < RIGID_ARM_SUBSTEPS; s++) {
        double t1 = r->th[0], t2 = r->th[1], d1 = r->dth[0], d2 = r->dth[1];
        double phi = t1 + t2, c2 = cos(t2), s2 = sin(t2);
        double m11 = r->j1 + (r->mh + r->m2) * r->l1 * r->l1 + r->i2 + 2 * r->m2 * r->l1 * r->lc2 * c2;
        double m12 = r->i2 + r->m2 * r->l1 * r->lc2 * c2, m22 = r->i2;
        double hc = r->m2 * r->l1 * r->lc2 * s2;
        double c_1 = -hc * (2 * d1 * d2 + d2 * d2), c_2 = hc * d1 * d1;
        double jx0 = -r->l1 * sin(t1) - r->l2 * sin(phi), jx1 = -r->l2 * sin(phi);
        double jy0 = r->l1 * cos(t1) + r->l2 * cos(phi), jy1 = r->l2 * cos(phi);
        double x = r->l1 * cos(t1) + r->l2 * cos(phi), y = r->l1 * sin(t1) + r->l2 * sin(phi);
        double pen = r->a * x + r->b * y - r->c;
        double dpen = r->a * (jx0 * d1 + jx1 * d2) + r->b * (jy0 * d1 + jy1 * d2);
        double f = pen > 0 ? RIGID_ARM_K_N_PER_M * pen + RIGID_ARM_D_N_S_PER_M * dpen : 0;
        if (f < 0) f = 0;
        r->f_n = f;
        double fx = -f * r->a, fy = -f * r->b;
        double q1 = tau[0] - c_1 + jx0 * fx + jy0 * fy, q2 = tau[1] - c_2 + jx1 * fx + jy1 * fy;
        double det = m11 * m22 - m12 * m12;
        double a1 = (m22 * q1 - m12 * q2) / det, a2 = (m11 * q2 - m12 * q1) / det;
        r->dth[0] = d1 + h * a1; r->dth[1] = d2 + h * a2;
        r->th[0] = t1 + h * r->dth[0]; r->th[1] = t2 + h * r->dth[1];
    }
}

/* The wall's force on the tip in link 2's root frame: axial along -e_a, transverse along e_n. */
static inline void rigid_arm_tip_force(const rigid_arm_t *r, double *axial_n, double *transverse_n) {
    double phi = r->th[0] + r->th[1];
    double fx = -r->f_n * r->a, fy = -r->f_n * r->b;
    *axial_n = -(fx * cos(phi) + fy * sin(phi));
    *transverse_n = fx * -sin(phi) + fy * cos(phi);
}

#endif /* RIGID_ARM_H */
