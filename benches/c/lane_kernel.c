/* A hand-written C kernel of the engine's fixed-step lane kernel, for
 * `cargo bench --bench versus_c`: the same model for a batch of closed-loop
 * runs on the integrated air-bearing law, with short-range forces, contact,
 * the paper's sliding-mode law with the amplifier limit (docs/model.md §2-§9),
 * any number of disk tones and Gaussian bumps per run (§7), the disk faded in
 * from the run's start state (§14), and the same per-step statistics the
 * engine keeps (FHM sums and extremes, contact events, voltage sums and
 * extremes, observer error), divergence check and lane freezing. The paper
 * case is one tone, no bumps, from rest; the yield case 16 tones and bumps
 * from each run's equilibrium.
 *
 * Layout: SoA blocks of W lanes (W = 8 unless built with -DW=4), one OpenMP
 * thread per block at a time; the lane loops are written for the vectoriser
 * (gcc -O3 -march=x86-64-v3, FMA contraction, no fast-math). The log is the
 * engine's branch-free one (engine/math.rs) so that both evaluate the same
 * function. Tones rotate their phasors by k V dt/2 per half step (an exact
 * sin/cos every RENORM half steps) and are projected onto the three pads; a
 * bump is evaluated only while its reach (6.5 sigma) covers a pad, found by
 * a window over the lane's bumps sorted by where their reach begins.
 *
 * Input (argv[1]): little-endian f64s: lanes, steps, settle_step, dt,
 * fade_in (s), P, then per run: P parameters in the order of `enum param`,
 * the 12 start states, the tone count nt, the bump count nb, nt x (amplitude,
 * wavenumber, phase) and nb x (centre, height, sigma) (benches/versus_c.rs
 * writes them). Output (argv[2]): per run h_min_nm, h_max_nm, v_mean_v,
 * contact_events as text. Prints "lane_steps_per_s <x>" on stdout.
 */
#include <math.h>
#include <float.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <omp.h>

enum param {
    FH0, INV_M_BODY, INV_INERTIA, INV_M, K_T, C_T, K_L, C_L, D_L, D_T, L_ARM, K_C, C_C, REACTION, G_ACT,
    BETA_K, ALPHA_K, K_FLOOR, BETA_C, ALPHA_C, C_KNEE, H_STAR, G_STAR, G_FH0,
    SR_A, SR_B, SR_E, SR_HSAT,
    H_CONTACT, K_CONTACT, C_CONTACT,
    A_ROWS, /* 18: a_rows[r][j], r-major */
    L_GAIN = A_ROWS + 18, /* 6 */
    B_Z = L_GAIN + 6, B_TH, C_M, C_INV_M, C_INV_G, C_G, C_FH0, LAMBDA, ETA, V_MAX,
    CSR_A, CSR_B, CSR_E, CSR_HSAT,
    FH0_DESIGN,
    VELOCITY, PAD0, PAD1, PAD2,
    NPARAM
};

#ifndef W
#define W 8
#endif
#define NS 12
#define RENORM 1024

static inline double mx(double a, double b) { return a > b ? a : b; }
static inline double mn(double a, double b) { return a < b ? a : b; }

/* engine/math.rs::ln: x = 2^e m, m in [1/sqrt2, sqrt2), 2 atanh((m-1)/(m+1)). */
static inline double ln_bf(double x) {
    const double LN2_HI = 6.931471803691238e-1, LN2_LO = 1.9082149292705877e-10;
    uint64_t bits;
    memcpy(&bits, &x, 8);
    /* The biased exponent as a double without an int64 conversion (AVX2 has
     * none): 2^52 + e read as a double, less 2^52. */
    uint64_t eb = ((bits >> 52) & 0x7ff) | 0x4330000000000000ULL;
    double ed;
    memcpy(&ed, &eb, 8);
    uint64_t mb = (bits & 0x000fffffffffffffULL) | 0x3ff0000000000000ULL;
    double m;
    memcpy(&m, &mb, 8);
    int big = m > 1.4142135623730951;
    m = big ? 0.5 * m : m;
    double ef = (ed - 4503599627370496.0 - 1023.0) + (big ? 1.0 : 0.0);
    double u = (m - 1.0) / (m + 1.0);
    double s = u * u, s2 = s * s, s4 = s2 * s2, s8 = s4 * s4;
#define C(i) (1.0 / (2 * (i) + 3))
    double p01 = fma(C(1), s, C(0)), p23 = fma(C(3), s, C(2)), p45 = fma(C(5), s, C(4));
    double p67 = fma(C(7), s, C(6)), p89 = fma(C(9), s, C(8));
    double p0_3 = fma(p23, s2, p01), p4_7 = fma(p67, s2, p45), p8_10 = fma(C(10), s2, p89);
    double p = fma(p8_10, s8, fma(p4_7, s4, p0_3));
#undef C
    double two_u = 2.0 * u;
    double lnm = fma(two_u, s * p, two_u);
    return fma(ef, LN2_HI, fma(ef, LN2_LO, lnm));
}

typedef struct { double v[NPARAM][W]; } block_params;
typedef struct { double z[3][W], r[3][W]; } disk_in;

/* Right-hand side of W lanes: plant (6), observer (6); aux outputs at the first stage. */
static inline void rhs(const block_params *restrict P, const double (*restrict x)[W], const disk_in *restrict d,
                       double (*restrict out)[W], double *restrict aux_h, double *restrict aux_v,
                       double *restrict aux_e) {
#define Q(k) P->v[k][l]
#pragma omp simd
    for (int l = 0; l < W; l++) {
        double z = x[0][l], zd = x[1][l], th = x[2][l], thd = x[3][l], zm = x[4][l], zmd = x[5][l];
        double h = Q(FH0) + zm - d->z[2][l];
        double hdot = zmd - d->r[2][l];
        /* short-range forces (Eq. 6, 7) */
        double inv = 1.0 / mx(h, Q(SR_HSAT));
        double inv2 = inv * inv, inv3 = inv2 * inv, inv9 = inv3 * inv3 * inv3;
        double f_sr = -Q(SR_A) * inv3 + Q(SR_B) * inv9 - Q(SR_E) * inv2;
        /* integrated air-bearing law (docs/model.md §3) */
        double h_nm = h * 1e9;
        double arg = mn(mx(h_nm, DBL_MIN), Q(H_STAR));
        double la = ln_bf(arg);
        double below = arg * fma(Q(BETA_K), la, Q(ALPHA_K) - Q(BETA_K));
        double above = fma(Q(K_FLOOR), h_nm - Q(H_STAR), Q(G_STAR));
        double g = h_nm <= Q(H_STAR) ? below : above;
        double el = (Q(G_FH0) - g) * 1e-9;
        double c = Q(BETA_C) * mn(mx(h_nm, 0.0), Q(C_KNEE)) + Q(ALPHA_C);
        double f_ab = el - c * hdot;
        /* contact penalty (docs/model.md §5) */
        double fk = mx(Q(K_CONTACT) * (Q(H_CONTACT) - h) - Q(C_CONTACT) * hdot, 0.0);
        fk = h < Q(H_CONTACT) ? fk : 0.0;
        double f_tip = f_ab + f_sr + fk;
        /* observer and the paper's sliding-mode law (Eq. 9-15) */
        double q0 = x[6][l], q1 = x[7][l], q2 = x[8][l], q3 = x[9][l], q4 = x[10][l], q5 = x[11][l];
        double y = h - Q(FH0_DESIGN);
        double e = y - q4;
        double hc = Q(C_FH0) + q4;
        double ic = 1.0 / mx(hc, Q(CSR_HSAT));
        double ic2 = ic * ic, ic3 = ic2 * ic, ic9 = ic3 * ic3 * ic3;
        double f_act = -Q(CSR_A) * ic3 + Q(CSR_B) * ic9 - Q(CSR_E) * ic2;
#define DOT(r) fma(Q(A_ROWS + 6 * (r) + 5), q5, fma(Q(A_ROWS + 6 * (r) + 4), q4, fma(Q(A_ROWS + 6 * (r) + 3), q3, \
               fma(Q(A_ROWS + 6 * (r) + 2), q2, fma(Q(A_ROWS + 6 * (r) + 1), q1, Q(A_ROWS + 6 * (r)) * q0)))))
        double a6q = DOT(2);
        double s = q5 + Q(LAMBDA) * q4;
        double inner = fma(Q(ETA), s, Q(LAMBDA) * fma(Q(L_GAIN + 4), e, q5) + fma(Q(L_GAIN + 5), e, a6q));
        double u = fma(Q(C_M), inner, f_act);
        double v_raw = -u * Q(C_INV_G);
        double v = mn(mx(v_raw, -Q(V_MAX)), Q(V_MAX));
        double ua = -Q(C_G) * v;
        out[6][l] = q1 + Q(L_GAIN) * e;
        out[7][l] = fma(Q(B_Z), ua, DOT(0) + Q(L_GAIN + 1) * e);
        out[8][l] = q3 + Q(L_GAIN + 2) * e;
        out[9][l] = fma(Q(B_TH), ua, DOT(1) + Q(L_GAIN + 3) * e);
        out[10][l] = q5 + Q(L_GAIN + 4) * e;
        out[11][l] = a6q + (f_act - ua) * Q(C_INV_M) + Q(L_GAIN + 5) * e;
#undef DOT
        /* body (docs/model.md §2) with the actuator force on the tip */
        double f_u = Q(G_ACT) * v;
        double f_t = -Q(K_T) * (z - Q(D_T) * th - d->z[1][l]) - Q(C_T) * (zd - Q(D_T) * thd - d->r[1][l]);
        double f_l = -Q(K_L) * (z + Q(D_L) * th - d->z[0][l]) - Q(C_L) * (zd + Q(D_L) * thd - d->r[0][l]);
        double f_c = -Q(K_C) * (zm - (z - Q(L_ARM) * th)) - Q(C_C) * (zmd - (zd - Q(L_ARM) * thd));
        double f_r = Q(REACTION) * f_u;
        out[0][l] = zd;
        out[1][l] = (f_t + f_l - f_c - f_r) * Q(INV_M_BODY);
        out[2][l] = thd;
        out[3][l] = fma(Q(L_ARM), f_r, Q(D_L) * f_l - Q(D_T) * f_t + Q(L_ARM) * f_c) * Q(INV_INERTIA);
        out[4][l] = zmd;
        out[5][l] = (f_c + (f_tip + f_u)) * Q(INV_M);
        aux_h[l] = h;
        aux_v[l] = v;
        aux_e[l] = e;
    }
#undef Q
}

/* One tone of every lane of a block (zero amplitude where a lane has fewer). */
typedef struct {
    double pc[W], ps[W], rc[W], rs[W], w[W], phase[W];
    double hre[3][W], him[3][W], rre[3][W], rim[3][W];
} tone;

/* One lane's bumps, sorted by where their reach begins, and each pad's window
 * [first, next) of those whose reach covers it. */
typedef struct {
    int n;
    double *centre, *height, *sigma, *inv_s2, *start, *end;
    int first[3], next[3];
} lane_bumps;

/* The disk of a block: its tones, bumps, pad offsets and velocity. */
typedef struct {
    int nt;
    tone *t;
    lane_bumps b[W];
    int any_bumps;
    double pad_s[3][W], vel[W], dt, fade_in;
    uint64_t half;
} disk;

static void disk_exact(disk *D) {
    for (int j = 0; j < D->nt; j++) {
        tone *t = &D->t[j];
        for (int l = 0; l < W; l++) {
            double th = t->w[l] * (double)D->half + t->phase[l];
            t->pc[l] = cos(th);
            t->ps[l] = sin(th);
        }
    }
}

/* The tones' heights and rates under the pads (added to d, which starts at 0). */
static inline void tone_project(const tone *restrict t, disk_in *restrict d) {
    for (int p = 0; p < 3; p++)
#pragma omp simd
        for (int l = 0; l < W; l++) {
            double c = t->pc[l], s = t->ps[l];
            d->z[p][l] = fma(s, t->hre[p][l], fma(c, t->him[p][l], d->z[p][l]));
            d->r[p][l] = fma(c, t->rre[p][l], fma(-s, t->rim[p][l], d->r[p][l]));
        }
}

/* Add the bumps under the pads at the current half step, moving each pad's
 * window first (a bump enters when the pad reaches its reach's start and
 * leaves once the pad is past its end). */
static void bumps_add(disk *D, disk_in *d) {
    double t = (double)D->half * 0.5 * D->dt;
    for (int l = 0; l < W; l++) {
        lane_bumps *b = &D->b[l];
        if (b->n == 0) continue;
        for (int p = 0; p < 3; p++) {
            double xi = D->vel[l] * t + D->pad_s[p][l];
            while (b->next[p] < b->n && b->start[b->next[p]] <= xi) b->next[p]++;
            while (b->first[p] < b->next[p] && b->end[b->first[p]] < xi) b->first[p]++;
            double z = d->z[p][l], r = d->r[p][l];
            for (int i = b->first[p]; i < b->next[p]; i++) {
                double dd = xi - b->centre[i];
                if (fabs(dd) > 6.5 * b->sigma[i]) continue;
                double w = b->height[i] * exp(-0.5 * dd * dd * b->inv_s2[i]);
                z += w;
                r += D->vel[l] * (-dd * b->inv_s2[i] * w);
            }
            d->z[p][l] = z;
            d->r[p][l] = r;
        }
    }
}

/* The disk under the pads at the current half step, faded in. */
static void disk_sample(disk *D, disk_in *d) {
    memset(d, 0, sizeof *d);
    for (int j = 0; j < D->nt; j++) tone_project(&D->t[j], d);
    if (D->any_bumps) bumps_add(D, d);
    double t = (double)D->half * 0.5 * D->dt;
    if (t < D->fade_in) {
        double f = 0.5 * (1.0 - cos(M_PI * t / D->fade_in));
        for (int p = 0; p < 3; p++)
            for (int l = 0; l < W; l++) {
                d->z[p][l] *= f;
                d->r[p][l] *= f;
            }
    }
}

/* Half a step on: rotate every tone's phasor (exactly every RENORM half
 * steps), then sample. */
static void disk_advance(disk *D, disk_in *d) {
    D->half++;
    if (D->half % RENORM == 0) {
        disk_exact(D);
    } else {
        for (int j = 0; j < D->nt; j++) {
            tone *t = &D->t[j];
#pragma omp simd
            for (int l = 0; l < W; l++) {
                double c = t->pc[l], s = t->ps[l];
                t->pc[l] = fma(c, t->rc[l], -(s * t->rs[l]));
                t->ps[l] = fma(s, t->rc[l], c * t->rs[l]);
            }
        }
    }
    disk_sample(D, d);
}

typedef struct {
    double n[W], sd[W], sd2[W], hmin[W], hmax[W], maxd[W], cont[W], ev[W], prev[W];
    double sv[W], sv2[W], vmin[W], vmax[W], se2[W], shd[W], shv[W];
} stats;

/* The RK4 stage state st = x + c k. */
static inline void stage(double (*restrict st)[W], const double (*restrict x)[W], double c,
                         const double (*restrict k)[W]) {
    for (int i = 0; i < NS; i++)
#pragma omp simd
        for (int l = 0; l < W; l++) st[i][l] = fma(c, k[i][l], x[i][l]);
}

/* One run's input: its parameters, start state, tones and bumps. */
typedef struct {
    const double *p, *x0, *tones, *bumps;
    int nt, nb;
} run_in;

static void run_block(const block_params *P, const run_in *runs, int nl, long steps, long settle, double dt,
                      double fade_in, double *res) {
    disk D;
    memset(&D, 0, sizeof D);
    D.dt = dt;
    D.fade_in = fade_in;
    for (int l = 0; l < nl; l++) D.nt = runs[l].nt > D.nt ? runs[l].nt : D.nt;
    D.t = aligned_alloc(64, sizeof(tone) * (D.nt > 0 ? D.nt : 1));
    memset(D.t, 0, sizeof(tone) * (D.nt > 0 ? D.nt : 1));
    for (int l = 0; l < W; l++) {
        const run_in *R = &runs[l < nl ? l : nl - 1];
        double v = P->v[VELOCITY][l];
        D.vel[l] = v;
        for (int p = 0; p < 3; p++) D.pad_s[p][l] = P->v[PAD0 + p][l];
        for (int j = 0; j < R->nt; j++) {
            tone *t = &D.t[j];
            double a = R->tones[3 * j], k = R->tones[3 * j + 1];
            t->w[l] = k * v * 0.5 * dt;
            t->phase[l] = R->tones[3 * j + 2];
            t->rc[l] = cos(t->w[l]);
            t->rs[l] = sin(t->w[l]);
            for (int p = 0; p < 3; p++) {
                double ks = k * P->v[PAD0 + p][l];
                t->hre[p][l] = a * cos(ks);
                t->him[p][l] = a * sin(ks);
                t->rre[p][l] = a * k * v * cos(ks);
                t->rim[p][l] = a * k * v * sin(ks);
            }
        }
        lane_bumps *b = &D.b[l];
        b->n = R->nb;
        D.any_bumps |= R->nb > 0;
        double *mem = malloc(sizeof(double) * 6 * (R->nb > 0 ? R->nb : 1));
        b->centre = mem;
        b->height = mem + R->nb;
        b->sigma = mem + 2 * R->nb;
        b->inv_s2 = mem + 3 * R->nb;
        b->start = mem + 4 * R->nb;
        b->end = mem + 5 * R->nb;
        /* Insertion sort by reach start (stable, as the engine's). */
        for (int i = 0; i < R->nb; i++) {
            double c = R->bumps[3 * i], h = R->bumps[3 * i + 1], sg = R->bumps[3 * i + 2];
            double st = c - 6.5 * sg;
            int j = i;
            while (j > 0 && b->start[j - 1] > st) {
                b->centre[j] = b->centre[j - 1];
                b->height[j] = b->height[j - 1];
                b->sigma[j] = b->sigma[j - 1];
                b->inv_s2[j] = b->inv_s2[j - 1];
                b->start[j] = b->start[j - 1];
                b->end[j] = b->end[j - 1];
                j--;
            }
            b->centre[j] = c;
            b->height[j] = h;
            b->sigma[j] = sg;
            b->inv_s2[j] = 1.0 / (sg * sg);
            b->start[j] = st;
            b->end[j] = c + 6.5 * sg;
        }
    }
    disk_exact(&D);
    double x[NS][W], st[NS][W], k0[NS][W], k1[NS][W], k2[NS][W], k3[NS][W];
    double ah[W], av[W], ae[W], on[W], dummy_h[W], dummy_v[W], dummy_e[W];
    for (int i = 0; i < NS; i++)
        for (int l = 0; l < W; l++) x[i][l] = runs[l < nl ? l : nl - 1].x0[i];
    stats S;
    memset(&S, 0, sizeof S);
    for (int l = 0; l < W; l++) {
        on[l] = l < nl ? 1.0 : 0.0;
        S.hmin[l] = S.vmin[l] = INFINITY;
        S.hmax[l] = S.vmax[l] = -INFINITY;
    }
    disk_in d0, dh;
    disk_sample(&D, &d0);
    const double dt6 = dt / 6.0, hdt = 0.5 * dt;
    for (long step = 0; step <= steps; step++) {
        rhs(P, (const double(*)[W])x, &d0, k0, ah, av, ae);
        int any = 0;
        for (int l = 0; l < W; l++) {
            int fin = 1;
            for (int i = 0; i < NS; i++) fin &= isfinite(x[i][l]);
            int ok = fin & (ah[l] >= -100e-9) & (ah[l] <= 1e-6);
            on[l] = (on[l] == 1.0 && ok) ? 1.0 : 0.0;
            any |= on[l] == 1.0;
        }
        if (step == steps || !any) break;
        if (step >= settle) {
#pragma omp simd
            for (int l = 0; l < W; l++) {
                double dd = (ah[l] - P->v[FH0_DESIGN][l]) * 1e9, hh = ah[l] * 1e9, v = av[l], e = ae[l] * 1e9;
                int first = S.n[l] == 0.0, act = on[l] == 1.0;
                double shd = first ? dd : S.shd[l], shv = first ? v : S.shv[l];
                double a = dd - shd, b = v - shv;
                double pen = P->v[H_CONTACT][l] - ah[l];
                int c = pen > 0.0;
                S.shd[l] = act ? shd : S.shd[l];
                S.shv[l] = act ? shv : S.shv[l];
                S.n[l] += act;
                S.sd[l] += act ? a : 0.0;
                S.sd2[l] += act ? a * a : 0.0;
                S.hmin[l] = act ? mn(hh, S.hmin[l]) : S.hmin[l];
                S.hmax[l] = act ? mx(hh, S.hmax[l]) : S.hmax[l];
                S.maxd[l] = act ? mx(fabs(dd), S.maxd[l]) : S.maxd[l];
                S.cont[l] += act & c;
                S.ev[l] += act & c & (S.prev[l] == 0.0);
                S.prev[l] = act ? (double)c : S.prev[l];
                S.sv[l] += act ? b : 0.0;
                S.sv2[l] += act ? b * b : 0.0;
                S.vmin[l] = act ? mn(v, S.vmin[l]) : S.vmin[l];
                S.vmax[l] = act ? mx(v, S.vmax[l]) : S.vmax[l];
                S.se2[l] += act ? e * e : 0.0;
            }
        }
        disk_advance(&D, &dh);
        stage(st, x, hdt, k0);
        rhs(P, (const double(*)[W])st, &dh, k1, dummy_h, dummy_v, dummy_e);
        stage(st, x, hdt, k1);
        rhs(P, (const double(*)[W])st, &dh, k2, dummy_h, dummy_v, dummy_e);
        disk_advance(&D, &d0);
        stage(st, x, dt, k2);
        rhs(P, (const double(*)[W])st, &d0, k3, dummy_h, dummy_v, dummy_e);
        for (int i = 0; i < NS; i++)
#pragma omp simd
            for (int l = 0; l < W; l++) {
                double nx = fma(dt6, fma(2.0, k2[i][l], fma(2.0, k1[i][l], k0[i][l])) + k3[i][l], x[i][l]);
                x[i][l] = on[l] == 1.0 ? nx : x[i][l];
            }
    }
    for (int l = 0; l < nl; l++) {
        res[4 * l] = S.hmin[l];
        res[4 * l + 1] = S.hmax[l];
        res[4 * l + 2] = S.shv[l] + S.sv[l] / mx(S.n[l], 1.0);
        res[4 * l + 3] = S.ev[l];
    }
    for (int l = 0; l < W; l++) free(D.b[l].centre);
    free(D.t);
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s PARAMS OUT\n", argv[0]);
        return 2;
    }
    FILE *f = fopen(argv[1], "rb");
    if (!f) { perror(argv[1]); return 1; }
    fseek(f, 0, SEEK_END);
    long bytes = ftell(f);
    fseek(f, 0, SEEK_SET);
    double *all = malloc(bytes);
    long nv = bytes / 8;
    if (nv < 6 || fread(all, 8, nv, f) != (size_t)nv) { fprintf(stderr, "short file\n"); return 1; }
    fclose(f);
    long lanes = (long)all[0], steps = (long)all[1], settle = (long)all[2];
    double dt = all[3], fade_in = all[4];
    if ((long)all[5] != NPARAM) { fprintf(stderr, "expected %d parameters, file has %ld\n", NPARAM, (long)all[5]); return 1; }
    run_in *runs = malloc(sizeof(run_in) * lanes);
    long at = 6;
    for (long r = 0; r < lanes; r++) {
        if (at + NPARAM + NS + 2 > nv) { fprintf(stderr, "short file at run %ld\n", r); return 1; }
        runs[r].p = all + at;
        runs[r].x0 = all + at + NPARAM;
        runs[r].nt = (int)all[at + NPARAM + NS];
        runs[r].nb = (int)all[at + NPARAM + NS + 1];
        at += NPARAM + NS + 2;
        runs[r].tones = all + at;
        runs[r].bumps = all + at + 3 * runs[r].nt;
        at += 3 * (runs[r].nt + runs[r].nb);
        if (at > nv) { fprintf(stderr, "short file at run %ld\n", r); return 1; }
    }
    long blocks = (lanes + W - 1) / W;
    block_params *bp = aligned_alloc(64, sizeof(block_params) * blocks);
    for (long b = 0; b < blocks; b++)
        for (int l = 0; l < W; l++) {
            long run = b * W + l < lanes ? b * W + l : lanes - 1;
            for (int k = 0; k < NPARAM; k++) bp[b].v[k][l] = runs[run].p[k];
        }
    double *res = calloc(blocks * W * 4, sizeof(double));
    double t0 = omp_get_wtime();
#pragma omp parallel for schedule(dynamic, 1)
    for (long b = 0; b < blocks; b++) {
        int nl = (int)(lanes - b * W < W ? lanes - b * W : W);
        run_block(&bp[b], runs + b * W, nl, steps, settle, dt, fade_in, res + b * W * 4);
    }
    double t1 = omp_get_wtime();
    printf("lane_steps_per_s %.6e\n", (double)lanes * (double)steps / (t1 - t0));
    FILE *o = fopen(argv[2], "w");
    if (!o) { perror(argv[2]); return 1; }
    for (long r = 0; r < lanes; r++)
        fprintf(o, "%.17g %.17g %.17g %.0f\n", res[4 * r], res[4 * r + 1], res[4 * r + 2], res[4 * r + 3]);
    fclose(o);
    return 0;
}
