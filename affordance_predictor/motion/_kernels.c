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
 * Layouts: decoder input weights w_ih (3H x 2d), their transpose wt_ih (2d x 3H), recurrent w_hh
 *   (3H x H) and wt_hh (H x 3H), output w_out (d x H) and wt_out (H x d), every one packed in panels
 *   (PANEL); gate order r, z, n (PyTorch's). The decoder's input [pos, vel] is normalised here,
 *   x_n = (x - in_shift) in_scale, before w_ih acts on it; the output layer has the velocity scale
 *   folded in (``VRED._kernel_weights``). Everything else is C-contiguous float32.
 *
 * Two builds of the passes (``_kernels_passes.h``, included twice): every weight in float32
 * (``ap_unroll``, ...), and the input and recurrent weights of both GRUs stored in IEEE float16
 * (``ap_unroll_h``, ...; x86-64 with AVX2, FMA and F16C, ``ap_has_half``). A pass on one or two
 * trajectories is bound by reading the weights (about 1.3 MB a step, from the L3 cache), so the
 * half-size weights make it about twice as fast; the arithmetic stays float32. Stored in float16,
 * a weight is off by up to 2^-11 of itself; the normalised input keeps that an error of the same
 * relative size in the gates (folded into weights that act on raw positions, up to 200, it
 * would not be: a cancellation against the bias).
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

/* Loads of 8 consecutive weights as float32: stored as float32, or as IEEE float16 (F16C). */
#define LOAD_F32(p) (*(const v8 *)(p))
#define LOAD_F16(p) ((v8)_mm256_cvtph_ps(_mm_loadu_si128((const __m128i *)(p))))

/* y_k += sum_j u_k[j] W[j, :] for K rows k (K = 1..6), W packed: the K x 16 outputs of a panel
 * stay in registers while its rows stream past once. Each output is summed in S partial sums
 * (rows j, j + S, j + 2S, ... in the s-th), added at the end of the panel: one sum per output is
 * one chain of dependent multiply-adds, which waits the multiply-add's latency at every row, so
 * with K = 1 (one trajectory) it would run at a quarter of the machine's rate; S K x 2 independent
 * chains (8 for K = 1, 2, 4; 10 and 12 for K = 5, 6, so that the five rows of a wrist and
 * stance adjoint read the weights once) keep it busy. SUF names the weight type's build, LOAD reads it,
 * ATTR is that build's target. */
#define ROWS_AXPY(SUF, WT, LOAD, ATTR, K, S)                                                          \
    static inline __attribute__((always_inline)) ATTR void rows_axpy##SUF##_##K(                      \
        int rows, int n, const float *restrict u, long us, const WT *restrict w, float *restrict y,   \
        long ys) {                                                                                     \
        for (int i0 = 0; i0 < n; i0 += PANEL) {                                                        \
            int full = i0 + PANEL <= n;                                                                \
            v8 a[S][K][2];                                                                             \
            for (int k = 0; k < K; ++k) {                                                              \
                if (full) {                                                                            \
                    a[0][k][0] = *(const v8 *)(y + k * ys + i0);                                       \
                    a[0][k][1] = *(const v8 *)(y + k * ys + i0 + 8);                                   \
                } else {                                                                               \
                    float tmp[PANEL] = {0};                                                            \
                    memcpy(tmp, y + k * ys + i0, sizeof(float) * (n - i0));                            \
                    a[0][k][0] = *(const v8 *)tmp;                                                     \
                    a[0][k][1] = *(const v8 *)(tmp + 8);                                               \
                }                                                                                      \
                for (int s = 1; s < S; ++s) a[s][k][0] = a[s][k][1] = (v8){0};                         \
            }                                                                                          \
            const WT *wr = w + (long)(i0 / PANEL) * rows * PANEL;                                      \
            int j = 0;                                                                                 \
            for (; j + S <= rows; j += S, wr += S * PANEL) {                                           \
                for (int s = 0; s < S; ++s) {                                                          \
                    v8 w0 = LOAD(wr + s * PANEL), w1 = LOAD(wr + s * PANEL + 8);                       \
                    for (int k = 0; k < K; ++k) {                                                      \
                        float p = u[k * us + j + s];                                                   \
                        a[s][k][0] += w0 * p;                                                          \
                        a[s][k][1] += w1 * p;                                                          \
                    }                                                                                  \
                }                                                                                      \
            }                                                                                          \
            for (; j < rows; ++j, wr += PANEL) {                                                       \
                v8 w0 = LOAD(wr), w1 = LOAD(wr + 8);                                                   \
                for (int k = 0; k < K; ++k) {                                                          \
                    float p = u[k * us + j];                                                           \
                    a[0][k][0] += w0 * p;                                                              \
                    a[0][k][1] += w1 * p;                                                              \
                }                                                                                      \
            }                                                                                          \
            for (int k = 0; k < K; ++k)                                                                \
                for (int s = 1; s < S; ++s) {                                                          \
                    a[0][k][0] += a[s][k][0];                                                          \
                    a[0][k][1] += a[s][k][1];                                                          \
                }                                                                                      \
            for (int k = 0; k < K; ++k) {                                                              \
                if (full) {                                                                            \
                    *(v8 *)(y + k * ys + i0) = a[0][k][0];                                             \
                    *(v8 *)(y + k * ys + i0 + 8) = a[0][k][1];                                         \
                } else {                                                                               \
                    float tmp[PANEL];                                                                  \
                    *(v8 *)tmp = a[0][k][0];                                                           \
                    *(v8 *)(tmp + 8) = a[0][k][1];                                                     \
                    memcpy(y + k * ys + i0, tmp, sizeof(float) * (n - i0));                            \
                }                                                                                      \
            }                                                                                          \
        }                                                                                              \
    }

/* y_k += u_k W for k < m: u (m x rows, row stride us), W (rows x n) packed, y (m x n, row stride
 * ys); and y[b] = bias + W x[b] for b < B from W's transpose wt (cols x rows), packed. */
#define ROWS_AXPY_ALL(SUF, WT, LOAD, ATTR)                                                            \
    ROWS_AXPY(SUF, WT, LOAD, ATTR, 1, 4)                                                              \
    ROWS_AXPY(SUF, WT, LOAD, ATTR, 2, 2)                                                              \
    ROWS_AXPY(SUF, WT, LOAD, ATTR, 3, 1)                                                              \
    ROWS_AXPY(SUF, WT, LOAD, ATTR, 4, 1)                                                              \
    ROWS_AXPY(SUF, WT, LOAD, ATTR, 5, 1)                                                              \
    ROWS_AXPY(SUF, WT, LOAD, ATTR, 6, 1)                                                              \
    static inline __attribute__((always_inline)) ATTR void rows_axpy##SUF(                            \
        int m, int rows, int n, const float *u, long us, const WT *w, float *y, long ys) {            \
        for (int k = 0; k < m; k += 6) {                                                               \
            int left = m - k;                                                                          \
            const float *uk = u + k * us;                                                              \
            float *yk = y + k * ys;                                                                    \
            if (left >= 6) rows_axpy##SUF##_6(rows, n, uk, us, w, yk, ys);                             \
            else if (left == 5) rows_axpy##SUF##_5(rows, n, uk, us, w, yk, ys);                        \
            else if (left == 4) rows_axpy##SUF##_4(rows, n, uk, us, w, yk, ys);                        \
            else if (left == 3) rows_axpy##SUF##_3(rows, n, uk, us, w, yk, ys);                        \
            else if (left == 2) rows_axpy##SUF##_2(rows, n, uk, us, w, yk, ys);                        \
            else rows_axpy##SUF##_1(rows, n, uk, us, w, yk, ys);                                       \
        }                                                                                              \
    }                                                                                                  \
    static inline __attribute__((always_inline)) ATTR void matvec_t##SUF(                             \
        const WT *restrict wt, const float *restrict bias, int rows, int cols, const float *restrict x, \
        int B, float *restrict y) {                                                                    \
        for (int b = 0; b < B; ++b) memcpy(y + (long)b * rows, bias, sizeof(float) * rows);            \
        rows_axpy##SUF(B, cols, rows, x, cols, wt, y, rows);                                           \
    }

ROWS_AXPY_ALL(_f32, float, LOAD_F32, )

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#include <immintrin.h>
#define HAVE_HALF 1
#define HALF_TARGET __attribute__((target("arch=x86-64-v3")))
ROWS_AXPY_ALL(_f16, unsigned short, LOAD_F16, HALF_TARGET)
#else
#define HAVE_HALF 0
#endif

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

/* The float32 build of the passes (every weight float32; each in an AVX2 + FMA clone and a
 * baseline one). */
#define PASS(name) name
#define PASS_ATTR HOT
#define WT float
#define AXPY_W rows_axpy_f32
#define MATVEC_W matvec_t_f32
#include "_kernels_passes.h"
#undef PASS
#undef PASS_ATTR
#undef WT
#undef AXPY_W
#undef MATVEC_W

#if HAVE_HALF
/* The float16 build: the input and recurrent weights in float16, the output layer in float32. */
#define PASS(name) name##_h
#define PASS_ATTR HALF_TARGET
#define WT unsigned short
#define AXPY_W rows_axpy_f16
#define MATVEC_W matvec_t_f16
#include "_kernels_passes.h"

/* Whether this CPU runs the float16 build. */
int ap_has_half(void) {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("f16c");
}
#else
int ap_has_half(void) { return 0; }
#endif

static struct PyModuleDef kernels_module = {
    PyModuleDef_HEAD_INIT, "_kernels",
    "The goal solver's C loops (ap_unroll, ap_adjoint, ap_gru_sequence and their float16 builds), "
    "called through ctypes.", -1,
    NULL, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__kernels(void) { return PyModule_Create(&kernels_module); }
