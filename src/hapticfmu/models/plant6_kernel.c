/* The 6-DOF plant's numerics in C: Eq. 2's terms, q'' and the RK4 step of plant6.py.
 *
 * A line-by-line transcription of StewartGough.terms (stewart.py) and Plant6DOF.advance, which
 * stay the reference this kernel is tested against (tests/fmu/test_plant6_kernel.py). numpy costs
 * ~1-2 us per small-array operation and terms() makes ~60 of them; here one evaluation is a
 * few hundred flops. Loaded with ctypes: the struct layouts below are mirrored in plant6.py.
 */
#include <math.h>
#include <string.h>

typedef struct {
    double base[6][3];   /* base joints B_i, base frame */
    double anchor[6][3]; /* platform joints a_i, platform frame */
    double home_height;
    double gravity[3];
    double platform_mass, inertia[3], com[3];
    double piston_mass, cylinder_mass, cylinder_offset, actuator_mass;
    double b_leg, f_coulomb, v_coulomb;
    double M_n[6], B_n[6];
} Device;

typedef struct {
    double q[6], qd[6], force[6];
    double M[6][6], passive[6]; /* at (q, qd): reused by the next step's first RK4 stage */
    double out[24];             /* pose, twist, leg lengths, F_xd */
} State;

/* Lets the ctypes side refuse a library whose structs differ from its mirror. */
int hf6_layout(void) { return (int)(sizeof(Device) * 1000 + sizeof(State)); }

enum { OK = 0, NOT_POSITIVE_DEFINITE = 1, DEGENERATE_LEG = 2 };

static void cross(const double a[3], const double b[3], double out[3]) {
    double o0 = a[1] * b[2] - a[2] * b[1], o1 = a[2] * b[0] - a[0] * b[2],
           o2 = a[0] * b[1] - a[1] * b[0];
    out[0] = o0; out[1] = o1; out[2] = o2;
}

static double dot(const double a[3], const double b[3]) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* -[v]x E, the 3x3 map from angle rates to the velocity of a point at v from the origin. */
static void neg_skew_times(const double v[3], const double E[3][3], double out[3][3]) {
    for (int k = 0; k < 3; k++) {
        out[0][k] = v[2] * E[1][k] - v[1] * E[2][k];
        out[1][k] = v[0] * E[2][k] - v[2] * E[0][k];
        out[2][k] = v[1] * E[0][k] - v[0] * E[1][k];
    }
}

/* The platform's orientation at (q, qd): rotation R, angle-rate map E, angular velocity w
 * and the part of its acceleration that does not depend on the angle accelerations. */
typedef struct {
    double R[3][3], E[3][3], w[3], w_dot0[3];
} Orientation;

static void orientation(const double q[6], const double qd[6], Orientation *o) {
    double ca = cos(q[3]), sa = sin(q[3]), cb = cos(q[4]), sb = sin(q[4]), cg = cos(q[5]),
           sg = sin(q[5]);
    double R[3][3] = {{cb * cg, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa},
                      {cb * sg, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa},
                      {-sb, cb * sa, cb * ca}};
    double E[3][3] = {{cb * cg, -sg, 0.0}, {cb * sg, cg, 0.0}, {-sb, 0.0, 1.0}};
    double da = qd[3], db = qd[4], dg = qd[5];
    memcpy(o->R, R, sizeof R);
    memcpy(o->E, E, sizeof E);
    o->w_dot0[0] = (-sb * db * cg - cb * sg * dg) * da - cg * dg * db;
    o->w_dot0[1] = (-sb * db * sg + cb * cg * dg) * da - sg * dg * db;
    o->w_dot0[2] = -cb * db * da;
    for (int j = 0; j < 3; j++) o->w[j] = E[j][0] * da + E[j][1] * db + E[j][2] * dg;
}

/* One leg's motion: platform joint r (world frame, from p), unit direction u, length L, the
 * map A from angle rates to the joint's velocity, the joint's acceleration without q'' and
 * the leg length's velocity and acceleration without q''. */
typedef struct {
    double r[3], u[3], A[3][3], P_dot[3], P_acc0[3], L, l_dot, l_acc0;
} Leg;

/* Leg i's motion and its row of J; DEGENERATE_LEG for a leg of no length. */
static int leg_motion(const Device *d, int i, const Orientation *o, const double q[6],
                      const double qd[6], Leg *leg, double J_row[6]) {
    double s[3], wxr[3], tmp[3], c[3], *r = leg->r, *u = leg->u;
    for (int j = 0; j < 3; j++)
        r[j] = o->R[j][0] * d->anchor[i][0] + o->R[j][1] * d->anchor[i][1] +
               o->R[j][2] * d->anchor[i][2];
    for (int j = 0; j < 3; j++) s[j] = q[j] + r[j] - d->base[i][j];
    s[2] += d->home_height;
    double L = sqrt(dot(s, s));
    if (!(L > 0.0)) return DEGENERATE_LEG;
    for (int j = 0; j < 3; j++) u[j] = s[j] / L;
    neg_skew_times(r, o->E, leg->A);
    cross(o->w, r, wxr);
    cross(o->w_dot0, r, leg->P_acc0);
    cross(o->w, wxr, tmp);
    for (int j = 0; j < 3; j++) {
        leg->P_dot[j] = qd[j] + wxr[j];
        leg->P_acc0[j] += tmp[j];
    }
    cross(r, u, c);
    for (int j = 0; j < 3; j++) {
        J_row[j] = u[j];
        J_row[3 + j] = c[0] * o->E[0][j] + c[1] * o->E[1][j] + c[2] * o->E[2][j];
    }
    leg->l_dot = dot(u, leg->P_dot);
    leg->l_acc0 = dot(u, leg->P_acc0) + (dot(leg->P_dot, leg->P_dot) - leg->l_dot * leg->l_dot) / L;
    leg->L = L;
    return OK;
}

/* What the six legs add up to: the blocks of M and the inertial and gravity forces and
 * torques at the platform joints. */
typedef struct {
    double Mpp[3][3], Mpr[3][3], Mrr[3][3];
    double f_in[3], f_g[3], t_in[3], t_g[3];
} LegSums;

/* The leg's cylinder at B_i + c u_i; W the 3x3 mass the joint P_i sees (piston + cylinder). */
static void add_leg_mass(const Device *d, const Leg *leg, LegSums *sums) {
    const double *g = d->gravity, *u = leg->u, L = leg->L, l_dot = leg->l_dot;
    double mp = d->piston_mass, mc = d->cylinder_mass, c_off = d->cylinder_offset;
    double k = c_off / L, wc = mc * k * k;
    double u_dot[3], u_acc0[3], W[3][3], WA[3][3], tmp[3];
    for (int j = 0; j < 3; j++) {
        u_dot[j] = (leg->P_dot[j] - u[j] * l_dot) / L;
        u_acc0[j] = (leg->P_acc0[j] - u[j] * leg->l_acc0 - 2.0 * u_dot[j] * l_dot) / L;
    }
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) W[a][b] = (a == b ? mp + wc : 0.0) - wc * u[a] * u[b];
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) WA[a][b] = W[a][0] * leg->A[0][b] + W[a][1] * leg->A[1][b] +
                                               W[a][2] * leg->A[2][b];
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) {
            sums->Mpp[a][b] += W[a][b];
            sums->Mpr[a][b] += WA[a][b];
            sums->Mrr[a][b] += leg->A[0][a] * WA[0][b] + leg->A[1][a] * WA[1][b] +
                               leg->A[2][a] * WA[2][b];
        }
    double v[3], f_in[3], f_g[3], ug = dot(u, g);
    for (int j = 0; j < 3; j++) v[j] = c_off * u_acc0[j];
    double uv = dot(u, v);
    for (int j = 0; j < 3; j++) {
        f_in[j] = mp * leg->P_acc0[j] + mc * k * (v[j] - u[j] * uv);
        f_g[j] = mp * g[j] + mc * k * (g[j] - u[j] * ug);
        sums->f_in[j] += f_in[j];
        sums->f_g[j] += f_g[j];
    }
    cross(leg->r, f_in, tmp);
    for (int j = 0; j < 3; j++) sums->t_in[j] += tmp[j];
    cross(leg->r, f_g, tmp);
    for (int j = 0; j < 3; j++) sums->t_g[j] += tmp[j];
}

/* M, V and the generalized gravity Qg of the legs, from their sums. */
static void legs_terms(const LegSums *sums, const double E[3][3], double M[6][6], double V[6],
                       double Qg[6]) {
    for (int a = 0; a < 3; a++) {
        V[a] = sums->f_in[a];
        Qg[a] = sums->f_g[a];
        V[3 + a] = E[0][a] * sums->t_in[0] + E[1][a] * sums->t_in[1] + E[2][a] * sums->t_in[2];
        Qg[3 + a] = E[0][a] * sums->t_g[0] + E[1][a] * sums->t_g[1] + E[2][a] * sums->t_g[2];
        for (int b = 0; b < 3; b++) {
            M[a][b] = sums->Mpp[a][b];
            M[a][3 + b] = sums->Mpr[a][b];
            M[3 + b][a] = sums->Mpr[a][b];
            M[3 + a][3 + b] = sums->Mrr[a][b];
        }
    }
}

/* Actuator reflected inertia along each leg. */
static void add_actuators(const Device *d, const double J[6][6], const double l_acc0[6],
                          double M[6][6], double V[6]) {
    double ma = d->actuator_mass;
    for (int a = 0; a < 6; a++) {
        double va = 0.0;
        for (int i = 0; i < 6; i++) va += J[i][a] * l_acc0[i];
        V[a] += ma * va;
        for (int b = 0; b < 6; b++) {
            double jj = 0.0;
            for (int i = 0; i < 6; i++) jj += J[i][a] * J[i][b];
            M[a][b] += ma * jj;
        }
    }
}

/* Platform: centre of mass p + R c_b, and rotation about it. */
static void add_platform(const Device *d, const Orientation *o, double M[6][6], double V[6],
                         double Qg[6]) {
    const double *g = d->gravity, *w = o->w, *w_dot0 = o->w_dot0;
    const double(*R)[3] = o->R, (*E)[3] = o->E;
    double m = d->platform_mass, rc[3], Ac[3][3], ac0[3], tmp[3], Iw[3][3], IE[3][3];
    for (int j = 0; j < 3; j++)
        rc[j] = R[j][0] * d->com[0] + R[j][1] * d->com[1] + R[j][2] * d->com[2];
    neg_skew_times(rc, E, Ac);
    cross(w_dot0, rc, ac0);
    cross(w, rc, tmp);
    cross(w, tmp, tmp);
    for (int j = 0; j < 3; j++) ac0[j] += tmp[j];
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            Iw[a][b] = R[a][0] * d->inertia[0] * R[b][0] + R[a][1] * d->inertia[1] * R[b][1] +
                       R[a][2] * d->inertia[2] * R[b][2];
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) IE[a][b] = Iw[a][0] * E[0][b] + Iw[a][1] * E[1][b] +
                                               Iw[a][2] * E[2][b];
    for (int a = 0; a < 3; a++) {
        M[a][a] += m;
        for (int b = 0; b < 3; b++) {
            M[a][3 + b] += m * Ac[a][b];
            M[3 + b][a] += m * Ac[a][b];
            double AA = Ac[0][a] * Ac[0][b] + Ac[1][a] * Ac[1][b] + Ac[2][a] * Ac[2][b];
            double EIE = E[0][a] * IE[0][b] + E[1][a] * IE[1][b] + E[2][a] * IE[2][b];
            M[3 + a][3 + b] += m * AA + EIE;
        }
    }
    double Iwd[3], Iww[3], wIw[3];
    for (int a = 0; a < 3; a++) {
        Iwd[a] = Iw[a][0] * w_dot0[0] + Iw[a][1] * w_dot0[1] + Iw[a][2] * w_dot0[2];
        Iww[a] = Iw[a][0] * w[0] + Iw[a][1] * w[1] + Iw[a][2] * w[2];
    }
    cross(w, Iww, wIw);
    for (int a = 0; a < 3; a++) {
        V[a] += m * ac0[a];
        Qg[a] += m * g[a];
    }
    for (int a = 0; a < 3; a++) {
        V[3 + a] += m * (Ac[0][a] * ac0[0] + Ac[1][a] * ac0[1] + Ac[2][a] * ac0[2]) +
                    E[0][a] * (Iwd[0] + wIw[0]) + E[1][a] * (Iwd[1] + wIw[1]) +
                    E[2][a] * (Iwd[2] + wIw[2]);
        Qg[3 + a] += m * (Ac[0][a] * g[0] + Ac[1][a] * g[1] + Ac[2][a] * g[2]);
    }
}

/* Eq. 2's terms at (q, qd): M, V, G, the leg Jacobian J, lengths and length rates. */
int hf6_terms(const Device *d, const double q[6], const double qd[6], double M[6][6],
              double V[6], double G[6], double J[6][6], double lengths[6], double rates[6]) {
    Orientation o;
    orientation(q, qd, &o);
    LegSums sums;
    memset(&sums, 0, sizeof sums);
    double l_acc0[6], Qg[6];
    for (int i = 0; i < 6; i++) {
        Leg leg;
        if (leg_motion(d, i, &o, q, qd, &leg, J[i]) != OK) return DEGENERATE_LEG;
        l_acc0[i] = leg.l_acc0;
        lengths[i] = leg.L;
        rates[i] = leg.l_dot;
        add_leg_mass(d, &leg, &sums);
    }
    legs_terms(&sums, o.E, M, V, Qg);
    add_actuators(d, (const double(*)[6])J, l_acc0, M, V);
    add_platform(d, &o, M, V, Qg);
    for (int a = 0; a < 6; a++) G[a] = -Qg[a];
    return OK;
}

/* Solve M x = b in place (b becomes x) by Cholesky: M is symmetric positive definite. */
static int solve_spd(const double M[6][6], double b[6]) {
    double L[6][6];
    for (int i = 0; i < 6; i++) {
        for (int j = 0; j <= i; j++) {
            double s = M[i][j];
            for (int k = 0; k < j; k++) s -= L[i][k] * L[j][k];
            if (i == j) {
                if (!(s > 0.0)) return NOT_POSITIVE_DEFINITE;
                L[i][i] = sqrt(s);
            } else {
                L[i][j] = s / L[j][j];
            }
        }
    }
    for (int i = 0; i < 6; i++) {
        for (int k = 0; k < i; k++) b[i] -= L[i][k] * b[k];
        b[i] /= L[i][i];
    }
    for (int i = 5; i >= 0; i--) {
        for (int k = i + 1; k < 6; k++) b[i] -= L[k][i] * b[k];
        b[i] /= L[i][i];
    }
    return OK;
}

/* M and the force-free side V + G + J^T f_legs at (q, qd). */
static int passive(const Device *d, const double q[6], const double qd[6], double M[6][6],
                   double out[6], double lengths[6]) {
    double V[6], G[6], J[6][6], rates[6], leg_force[6];
    int err = hf6_terms(d, q, qd, M, V, G, J, lengths, rates);
    if (err) return err;
    for (int i = 0; i < 6; i++) {
        leg_force[i] = d->b_leg * rates[i];
        if (d->f_coulomb > 0.0) leg_force[i] += d->f_coulomb * tanh(rates[i] / d->v_coulomb);
    }
    for (int a = 0; a < 6; a++) {
        double jf = 0.0;
        for (int i = 0; i < 6; i++) jf += J[i][a] * leg_force[i];
        out[a] = V[a] + G[a] + jf;
    }
    return OK;
}

static int acceleration(const Device *d, const double q[6], const double qd[6],
                        const double force[6], double qdd[6]) {
    double M[6][6], p[6], lengths[6];
    int err = passive(d, q, qd, M, p, lengths);
    if (err) return err;
    for (int a = 0; a < 6; a++) qdd[a] = force[a] - p[a];
    return solve_spd(M, qdd);
}

/* The state's terms (kept for the next step) and its outputs under the held force. */
static int update_outputs(const Device *d, State *s) {
    double lengths[6], qdd[6];
    int err = passive(d, s->q, s->qd, s->M, s->passive, lengths);
    if (err) return err;
    for (int a = 0; a < 6; a++) qdd[a] = s->force[a] - s->passive[a];
    err = solve_spd(s->M, qdd);
    if (err) return err;
    for (int a = 0; a < 6; a++) {
        s->out[a] = s->q[a];
        s->out[6 + a] = s->qd[a];
        s->out[12 + a] = lengths[a];
        s->out[18 + a] = s->force[a] - d->M_n[a] * qdd[a] - d->B_n[a] * s->qd[a];
    }
    return OK;
}

int hf6_reset(const Device *d, State *s) {
    memset(s->force, 0, sizeof s->force);
    return update_outputs(d, s);
}

/* One communication step of dt in n equal RK4 sub-steps, the force held over it. */
int hf6_advance(const Device *d, State *s, const double force[6], double dt, int n) {
    double h = dt / n, q[6], qd[6], a1[6], a2[6], a3[6], a4[6], q2[6], v2[6], q3[6], v3[6],
           q4[6], v4[6];
    int err;
    memcpy(q, s->q, sizeof q);
    memcpy(qd, s->qd, sizeof qd);
    for (int i = 0; i < n; i++) {
        if (i == 0) {
            for (int a = 0; a < 6; a++) a1[a] = force[a] - s->passive[a];
            if ((err = solve_spd(s->M, a1))) return err;
        } else if ((err = acceleration(d, q, qd, force, a1))) {
            return err;
        }
        for (int a = 0; a < 6; a++) {
            q2[a] = q[a] + 0.5 * h * qd[a];
            v2[a] = qd[a] + 0.5 * h * a1[a];
        }
        if ((err = acceleration(d, q2, v2, force, a2))) return err;
        for (int a = 0; a < 6; a++) {
            q3[a] = q[a] + 0.5 * h * v2[a];
            v3[a] = qd[a] + 0.5 * h * a2[a];
        }
        if ((err = acceleration(d, q3, v3, force, a3))) return err;
        for (int a = 0; a < 6; a++) {
            q4[a] = q[a] + h * v3[a];
            v4[a] = qd[a] + h * a3[a];
        }
        if ((err = acceleration(d, q4, v4, force, a4))) return err;
        for (int a = 0; a < 6; a++) {
            q[a] = q[a] + (h / 6.0) * (qd[a] + 2.0 * v2[a] + 2.0 * v3[a] + v4[a]);
            qd[a] = qd[a] + (h / 6.0) * (a1[a] + 2.0 * a2[a] + 2.0 * a3[a] + a4[a]);
        }
    }
    memcpy(s->q, q, sizeof q);
    memcpy(s->qd, qd, sizeof qd);
    memcpy(s->force, force, sizeof s->force);
    return update_outputs(d, s);
}
