/* A hand-written C kernel of the paper case (issue 16's reference shape),
 * for `cargo bench --bench versus_c`: the same model as the engine's lane
 * kernel for a batch of closed-loop runs on the integrated air-bearing law,
 * with short-range forces, contact, one disk tone and the paper's
 * sliding-mode law (docs/model.md §2-§9), the same per-step statistics the engine
 * keeps (FHM sums and extremes, contact events, voltage sums and extremes,
 * observer error) and the same divergence check and lane freezing.
 *
 * Layout: SoA blocks of 8 lanes, one OpenMP thread per block at a time; the
 * lane loops are written for the vectoriser (gcc -O3 -march=x86-64-v3, FMA
 * contraction, no fast-math). The log is the engine's branch-free one
 * (engine/math.rs) so that both evaluate the same function.
 *
 * Input (argv[1]): little-endian f64s: lanes, steps, settle_step, dt, P, then
 * lanes x P parameters in the order of `enum param` (benches/versus_c.rs
 * writes them). Output (argv[2]): per lane h_min_nm, h_max_nm, v_mean_v,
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
    AMP, WAVENUMBER, PHASE, VELOCITY, PAD0, PAD1, PAD2,
    NPARAM
};

#define W 8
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

typedef struct {
    double pc[W], ps[W], rc[W], rs[W], w[W], phase[W];
    double hre[3][W], him[3][W], rre[3][W], rim[3][W];
    uint64_t half;
} tone;

static void tone_exact(tone *t) {
    for (int l = 0; l < W; l++) {
        double th = t->w[l] * (double)t->half + t->phase[l];
        t->pc[l] = cos(th);
        t->ps[l] = sin(th);
    }
}

static inline void tone_project(const tone *t, disk_in *d) {
    for (int p = 0; p < 3; p++)
#pragma omp simd
        for (int l = 0; l < W; l++) {
            double c = t->pc[l], s = t->ps[l];
            d->z[p][l] = fma(s, t->hre[p][l], c * t->him[p][l]);
            d->r[p][l] = fma(c, t->rre[p][l], -s * t->rim[p][l]);
        }
}

static inline void tone_advance(tone *t, disk_in *d) {
    t->half++;
    if (t->half % RENORM == 0) {
        tone_exact(t);
    } else {
#pragma omp simd
        for (int l = 0; l < W; l++) {
            double c = t->pc[l], s = t->ps[l];
            t->pc[l] = fma(c, t->rc[l], -(s * t->rs[l]));
            t->ps[l] = fma(s, t->rc[l], c * t->rs[l]);
        }
    }
    tone_project(t, d);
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

static void run_block(const block_params *P, int nl, long steps, long settle, double dt, double *res) {
    tone t;
    memset(&t, 0, sizeof t);
    for (int l = 0; l < W; l++) {
        double k = P->v[WAVENUMBER][l], v = P->v[VELOCITY][l], a = P->v[AMP][l];
        t.w[l] = k * v * 0.5 * dt;
        t.phase[l] = P->v[PHASE][l];
        t.rc[l] = cos(t.w[l]);
        t.rs[l] = sin(t.w[l]);
        for (int p = 0; p < 3; p++) {
            double ks = k * P->v[PAD0 + p][l];
            t.hre[p][l] = a * cos(ks);
            t.him[p][l] = a * sin(ks);
            t.rre[p][l] = a * k * v * cos(ks);
            t.rim[p][l] = a * k * v * sin(ks);
        }
    }
    tone_exact(&t);
    double x[NS][W], st[NS][W], k0[NS][W], k1[NS][W], k2[NS][W], k3[NS][W];
    double ah[W], av[W], ae[W], on[W], dummy_h[W], dummy_v[W], dummy_e[W];
    memset(x, 0, sizeof x);
    stats S;
    memset(&S, 0, sizeof S);
    for (int l = 0; l < W; l++) {
        on[l] = l < nl ? 1.0 : 0.0;
        S.hmin[l] = S.vmin[l] = INFINITY;
        S.hmax[l] = S.vmax[l] = -INFINITY;
    }
    disk_in d0, dh;
    tone_project(&t, &d0);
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
        tone_advance(&t, &dh);
        stage(st, x, hdt, k0);
        rhs(P, (const double(*)[W])st, &dh, k1, dummy_h, dummy_v, dummy_e);
        stage(st, x, hdt, k1);
        rhs(P, (const double(*)[W])st, &dh, k2, dummy_h, dummy_v, dummy_e);
        tone_advance(&t, &d0);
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
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s PARAMS OUT\n", argv[0]);
        return 2;
    }
    FILE *f = fopen(argv[1], "rb");
    if (!f) { perror(argv[1]); return 1; }
    double hdr[5];
    if (fread(hdr, 8, 5, f) != 5) { fprintf(stderr, "short header\n"); return 1; }
    long lanes = (long)hdr[0], steps = (long)hdr[1], settle = (long)hdr[2];
    double dt = hdr[3];
    if ((long)hdr[4] != NPARAM) { fprintf(stderr, "expected %d parameters, file has %ld\n", NPARAM, (long)hdr[4]); return 1; }
    double *all = malloc(sizeof(double) * lanes * NPARAM);
    if (fread(all, 8, lanes * NPARAM, f) != (size_t)(lanes * NPARAM)) { fprintf(stderr, "short file\n"); return 1; }
    fclose(f);
    long blocks = (lanes + W - 1) / W;
    block_params *bp = aligned_alloc(64, sizeof(block_params) * blocks);
    for (long b = 0; b < blocks; b++)
        for (int l = 0; l < W; l++) {
            long run = b * W + l < lanes ? b * W + l : lanes - 1;
            for (int k = 0; k < NPARAM; k++) bp[b].v[k][l] = all[run * NPARAM + k];
        }
    double *res = calloc(blocks * W * 4, sizeof(double));
    double t0 = omp_get_wtime();
#pragma omp parallel for schedule(dynamic, 1)
    for (long b = 0; b < blocks; b++) {
        int nl = (int)(lanes - b * W < W ? lanes - b * W : W);
        run_block(&bp[b], nl, steps, settle, dt, res + b * W * 4);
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
