/*
 * The goal solver's inner loops in C: the VRED decoder unrolled over the horizon (with or without
 * the tape the adjoint needs), its adjoint pass, and the encoder GRU over a history.
 *
 * Why: one unroll is 30 sequential GRU steps on batches of one or two, a few dozen small
 * operations a step. Through PyTorch each operation costs microseconds of dispatch and the
 * matrix-vector products run a general GEMM; here a step is three weight-streaming loops and one
 * pass over the gates, so an unroll costs about what reading the weights costs. The maths is the
 * same as ``model.py``'s TorchScript functions (``test_kernels.py`` holds them to each other);
 * PyTorch keeps everything that trains.
 *
 * Layouts (all float32):
 *   decoder input weights w_ih (3H x 2d), their transpose wt_ih (2d x 3H), recurrent w_hh (3H x H)
 *   and wt_hh (H x 3H), output w_out (d x H) and wt_out (H x d), every one packed in panels (PANEL);
 *   gate order r, z, n (PyTorch's). The normalisation is folded into the weights (``VRED._folded``).
 *   Everything else is C-contiguous.
 *
 * Functions are called through ctypes (which releases the interpreter lock for the call). This
 * file is also a Python extension module (``PyInit__kernels``) so that setuptools builds and
 * installs it next to the package; the module itself holds nothing.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
/* An AVX2 + FMA build of each hot function next to the baseline one, chosen at load time. */
#define HOT __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define HOT
#endif

/* Helpers are inlined into each build of their callers, so that they get its instruction set. */
#define INLINE static inline __attribute__((always_inline))

/* e^x for the gates, within 3 ulp of the double-precision exp on the clamped range (checked at
 * 2e7 points of [-87, 87]): x = k ln2 + r, |r| <= ln2/2, a degree-6
 * polynomial for e^r (Taylor coefficients), 2^k from the exponent bits. Written out so that the
 * gate loops vectorise (libm's expf does not). */
INLINE float gate_exp(float x) {
    x = x < -87.0f ? -87.0f : (x > 87.0f ? 87.0f : x);
    float k = __builtin_floorf(x * 1.44269504088896341f + 0.5f);
    float r = x - k * 0.693359375f;          /* ln2 in two parts, for an exact first product */
    r = r + k * 2.12194440e-4f;
    float p = 1.0f / 720.0f;
    p = p * r + 1.0f / 120.0f;
    p = p * r + 1.0f / 24.0f;
    p = p * r + 1.0f / 6.0f;
    p = p * r + 0.5f;
    p = p * r + 1.0f;
    p = p * r + 1.0f;
    union { float f; int i; } s;
    s.i = ((int)k + 127) << 23;
    return p * s.f;
}

INLINE float gate_sigmoid(float x) { return 1.0f / (1.0f + gate_exp(-x)); }
INLINE float gate_tanh(float x) { return 1.0f - 2.0f / (1.0f + gate_exp(2.0f * x)); }

typedef float v8 __attribute__((vector_size(32), aligned(4)));   /* 8 floats, unaligned loads */

/* Weights are packed in column panels of 16 (``kernels.pack``): a (rows x n) matrix W becomes
 * ceil(n / 16) panels of (rows x 16), zero-padded, each contiguous, so that the products below
 * read it as one forward stream. */
#define PANEL 16

/* y_k += sum_j u_k[j] W[j, :] for K rows k (K = 1..4), W packed: the K x 16 outputs of a panel
 * stay in registers while its rows stream past once. */
#define ROWS_AXPY(K)                                                                                   \
    INLINE void rows_axpy_##K(int rows, int n, const float *restrict u, long us, const float *restrict w, \
                              float *restrict y, long ys) {                                           \
        for (int i0 = 0; i0 < n; i0 += PANEL) {                                                        \
            int full = i0 + PANEL <= n;                                                                \
            v8 a[K][2];                                                                                \
            for (int k = 0; k < K; ++k) {                                                              \
                if (full) {                                                                            \
                    a[k][0] = *(const v8 *)(y + k * ys + i0);                                          \
                    a[k][1] = *(const v8 *)(y + k * ys + i0 + 8);                                      \
                } else {                                                                               \
                    float tmp[PANEL] = {0};                                                            \
                    memcpy(tmp, y + k * ys + i0, sizeof(float) * (n - i0));                            \
                    a[k][0] = *(const v8 *)tmp;                                                        \
                    a[k][1] = *(const v8 *)(tmp + 8);                                                  \
                }                                                                                      \
            }                                                                                          \
            const float *wr = w + (long)(i0 / PANEL) * rows * PANEL;                                   \
            for (int j = 0; j < rows; ++j, wr += PANEL) {                                              \
                v8 w0 = *(const v8 *)wr, w1 = *(const v8 *)(wr + 8);                                  \
                for (int k = 0; k < K; ++k) {                                                          \
                    float p = u[k * us + j];                                                           \
                    a[k][0] += w0 * p;                                                                 \
                    a[k][1] += w1 * p;                                                                 \
                }                                                                                      \
            }                                                                                          \
            for (int k = 0; k < K; ++k) {                                                              \
                if (full) {                                                                            \
                    *(v8 *)(y + k * ys + i0) = a[k][0];                                                \
                    *(v8 *)(y + k * ys + i0 + 8) = a[k][1];                                            \
                } else {                                                                               \
                    float tmp[PANEL];                                                                  \
                    *(v8 *)tmp = a[k][0];                                                              \
                    *(v8 *)(tmp + 8) = a[k][1];                                                        \
                    memcpy(y + k * ys + i0, tmp, sizeof(float) * (n - i0));                            \
                }                                                                                      \
            }                                                                                          \
        }                                                                                              \
    }
ROWS_AXPY(1)
ROWS_AXPY(2)
ROWS_AXPY(3)
ROWS_AXPY(4)

/* y_k += u_k W for k < m: u (m x rows, row stride us), W (rows x n) packed, y (m x n, row stride ys). */
INLINE void rows_axpy(int m, int rows, int n, const float *u, long us, const float *w, float *y, long ys) {
    for (int k = 0; k < m; k += 4) {
        int left = m - k;
        const float *uk = u + k * us;
        float *yk = y + k * ys;
        if (left >= 4) rows_axpy_4(rows, n, uk, us, w, yk, ys);
        else if (left == 3) rows_axpy_3(rows, n, uk, us, w, yk, ys);
        else if (left == 2) rows_axpy_2(rows, n, uk, us, w, yk, ys);
        else rows_axpy_1(rows, n, uk, us, w, yk, ys);
    }
}

/* y[b] = bias + W x[b] for b < B, from W's transpose wt (cols x rows), packed. */
INLINE void matvec_t(const float *restrict wt, const float *restrict bias, int rows, int cols,
                     const float *restrict x, int B, float *restrict y) {
    for (int b = 0; b < B; ++b) memcpy(y + (long)b * rows, bias, sizeof(float) * rows);
    rows_axpy(B, cols, rows, x, cols, wt, y, rows);
}

/* One GRU cell on B rows: h <- (1 - z) n + z h from the pre-activations gi, gh (B x 3H). With
 * ``coef`` (B x 5H, may be NULL) also what the adjoint needs of this step: c_r, c_z, c_n, c_n r
 * (d gate pre-activation / d h') and z. */
INLINE void gru_gates(int B, int H, const float *restrict gi, const float *restrict gh, float *restrict h,
                      float *restrict coef, long coef_stride) {
    for (int b = 0; b < B; ++b) {
        const float *gib = gi + (long)b * 3 * H, *ghb = gh + (long)b * 3 * H;
        float *restrict hb = h + (long)b * H;
        float *restrict c = coef ? coef + b * coef_stride : NULL;
        for (int j = 0; j < H; ++j) {
            float r = gate_sigmoid(gib[j] + ghb[j]);
            float z = gate_sigmoid(gib[H + j] + ghb[H + j]);
            float ghn = ghb[2 * H + j];
            float n = gate_tanh(gib[2 * H + j] + r * ghn);
            float hp = hb[j];
            hb[j] = n + z * (hp - n);
            if (c) {
                float cn = (1.0f - z) * (1.0f - n * n);
                c[j] = cn * ghn * r * (1.0f - r);
                c[H + j] = (hp - n) * z * (1.0f - z);
                c[2 * H + j] = cn;
                c[3 * H + j] = cn * r;
                c[4 * H + j] = z;
            }
        }
    }
}

/* The decoder unrolled ``steps`` steps for B trajectories:
 *   h' = GRU([pos, vel], h); vel = W_out h' + b_out + delta_t; pos = pos + vel.
 * h0 (B x H), pos0 and vel0 (B x d), delta (B x T x d) or NULL; out (B x steps x d).
 * tape (B x steps x 5H) or NULL: per step the adjoint's coefficients (``gru_gates``).
 * work: at least B * (H + 2d + 6H + d) floats. */
HOT void ap_unroll(int B, int H, int d, int steps, int T, const float *h0, const float *pos0, const float *vel0,
                   const float *delta, const float *wt_ih, const float *b_ih, const float *wt_hh, const float *b_hh,
                   const float *wt_out, const float *b_out, float *out, float *tape, float *work) {
    float *h = work, *x = h + (long)B * H, *gi = x + (long)B * 2 * d, *gh = gi + (long)B * 3 * H,
          *vel = gh + (long)B * 3 * H;
    memcpy(h, h0, sizeof(float) * B * H);
    for (int b = 0; b < B; ++b) {
        memcpy(x + (long)b * 2 * d, pos0 + (long)b * d, sizeof(float) * d);
        memcpy(x + (long)b * 2 * d + d, vel0 + (long)b * d, sizeof(float) * d);
    }
    long coef_stride = (long)steps * 5 * H;
    for (int t = 0; t < steps; ++t) {
        matvec_t(wt_ih, b_ih, 3 * H, 2 * d, x, B, gi);
        matvec_t(wt_hh, b_hh, 3 * H, H, h, B, gh);
        gru_gates(B, H, gi, gh, h, tape ? tape + (long)t * 5 * H : NULL, coef_stride);
        matvec_t(wt_out, b_out, d, H, h, B, vel);
        for (int b = 0; b < B; ++b) {
            float *xb = x + (long)b * 2 * d;
            const float *db = delta ? delta + ((long)b * T + t) * d : NULL;
            float *ob = out + ((long)b * steps + t) * d;
            for (int i = 0; i < d; ++i) {
                float v = vel[(long)b * d + i] + (db ? db[i] : 0.0f);
                xb[d + i] = v;
                xb[i] += v;
                ob[i] = xb[i];
            }
        }
    }
}

/* The adjoint of one taped unroll (``ap_unroll`` with B = 1): the gradients of seeds_k . pos_steps
 * (seeds m x d) with respect to every control, grad (m x T x d), zero after ``steps`` steps.
 * work: at least m * (4d + 5H) floats. */
HOT void ap_adjoint(int m, int H, int d, int steps, int T, const float *tape, const float *seeds,
                    const float *w_ih, const float *w_hh, const float *w_out, float *grad, float *work) {
    float *a_pos = work, *a_vel = a_pos + (long)m * d, *a_v = a_vel + (long)m * d, *a_h = a_v + (long)m * 2 * d,
          *a_hn = a_h + (long)m * H, *u = a_hn + (long)m * H;
    memcpy(a_pos, seeds, sizeof(float) * m * d);
    memset(a_vel, 0, sizeof(float) * m * d);
    memset(a_h, 0, sizeof(float) * m * H);
    memset(grad, 0, sizeof(float) * m * T * d);
    for (int t = steps - 1; t >= 0; --t) {
        const float *c = tape + (long)t * 5 * H;
        const float *cr = c, *cz = c + H, *cn = c + 2 * H, *cnr = c + 3 * H, *z = c + 4 * H;
        for (int k = 0; k < m; ++k) {
            float *av = a_v + (long)k * d;
            for (int i = 0; i < d; ++i) av[i] = a_vel[(long)k * d + i] + a_pos[(long)k * d + i];
            memcpy(grad + ((long)k * T + t) * d, av, sizeof(float) * d);
        }
        /* through the output layer: a_hn = a_h + a_v W_out */
        memcpy(a_hn, a_h, sizeof(float) * m * H);
        rows_axpy(m, d, H, a_v, d, w_out, a_hn, H);
        /* the input path: a_x = sum_g (a_hn c_gi_g) W_ih_g, into a_pos (first d) and a_vel (last d);
         * each weight row is read once for all m seeds */
        for (int k = 0; k < m; ++k) {
            float *restrict uk = u + (long)k * 3 * H;
            const float *ahn = a_hn + (long)k * H;
            for (int j = 0; j < H; ++j) {
                uk[j] = ahn[j] * cr[j];
                uk[H + j] = ahn[j] * cz[j];
                uk[2 * H + j] = ahn[j] * cn[j];
            }
        }
        float *restrict ax = a_v;           /* a_v is used up: it holds a_x (m x 2d) now */
        memset(ax, 0, sizeof(float) * m * 2 * d);
        rows_axpy(m, 3 * H, 2 * d, u, 3 * H, w_ih, ax, 2 * d);
        for (int k = 0; k < m; ++k)
            for (int i = 0; i < d; ++i) {
                a_pos[(long)k * d + i] += ax[(long)k * 2 * d + i];
                a_vel[(long)k * d + i] = ax[(long)k * 2 * d + d + i];
            }
        /* the recurrent path: a_h = a_hn z + sum_g (a_hn c_gh_g) W_hh_g */
        for (int k = 0; k < m; ++k) {
            float *restrict uk = u + (long)k * 3 * H;
            const float *ahn = a_hn + (long)k * H;
            float *restrict ah = a_h + (long)k * H;
            for (int j = 0; j < H; ++j) {
                uk[2 * H + j] = ahn[j] * cnr[j];
                ah[j] = ahn[j] * z[j];
            }
        }
        rows_axpy(m, 3 * H, H, u, 3 * H, w_hh, a_h, H);
    }
}

/* A GRU over given inputs (the encoder): x (B x steps x n_in), h (B x H) in and out.
 * work: at least B * (n_in + 6H) floats. */
HOT void ap_gru_sequence(int B, int H, int n_in, int steps, const float *x, const float *wt_ih, const float *b_ih,
                         const float *wt_hh, const float *b_hh, float *h, float *work) {
    float *xt = work, *gi = xt + (long)B * n_in, *gh = gi + (long)B * 3 * H;
    for (int t = 0; t < steps; ++t) {
        for (int b = 0; b < B; ++b)
            memcpy(xt + (long)b * n_in, x + ((long)b * steps + t) * n_in, sizeof(float) * n_in);
        matvec_t(wt_ih, b_ih, 3 * H, n_in, xt, B, gi);
        matvec_t(wt_hh, b_hh, 3 * H, H, h, B, gh);
        gru_gates(B, H, gi, gh, h, NULL, 0);
    }
}

static struct PyModuleDef kernels_module = {
    PyModuleDef_HEAD_INIT, "_kernels",
    "The goal solver's C loops (ap_unroll, ap_adjoint, ap_gru_sequence), called through ctypes.", -1,
    NULL, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__kernels(void) { return PyModule_Create(&kernels_module); }
