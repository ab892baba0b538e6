/*
 * The passes of ``_kernels.c``, written once for both weight types. Included by it twice, with
 *   PASS(name)  the public name of this build (name, or name_h for float16 weights),
 *   PASS_ATTR   its target attribute,
 *   WT          the type of the GRUs' input and recurrent weights (float, or float16 bits),
 *   AXPY_W, MATVEC_W   ``rows_axpy`` and ``matvec_t`` for weights of type WT.
 * The decoder's output layer is float32 in both (``rows_axpy_f32``, ``matvec_t_f32``).
 */

/* The decoder unrolled ``steps`` steps for B trajectories:
 *   h' = GRU(x_n, h) with x_n = ([pos, vel] - in_shift) in_scale; vel = W_out h' + b_out + delta_t;
 *   pos = pos + vel.
 * h0 (B x H), pos0 and vel0 (B x d), delta (B x T x d) or NULL; out (B x steps x d).
 * tape (B x steps x 5H) or NULL: per step the adjoint's coefficients (``gru_gates``).
 * work: at least B * (7H + 5d) floats. */
PASS_ATTR void PASS(ap_unroll)(int B, int H, int d, int steps, int T, const float *h0, const float *pos0,
                               const float *vel0, const float *delta, const WT *wt_ih, const float *b_ih,
                               const float *in_shift, const float *in_scale, const WT *wt_hh,
                               const float *b_hh, const float *wt_out, const float *b_out, float *out,
                               float *tape, float *work) {
    float *h = work, *x = h + (long)B * H, *xn = x + (long)B * 2 * d, *gi = xn + (long)B * 2 * d,
          *gh = gi + (long)B * 3 * H, *vel = gh + (long)B * 3 * H;
    memcpy(h, h0, sizeof(float) * B * H);
    for (int b = 0; b < B; ++b) {
        memcpy(x + (long)b * 2 * d, pos0 + (long)b * d, sizeof(float) * d);
        memcpy(x + (long)b * 2 * d + d, vel0 + (long)b * d, sizeof(float) * d);
    }
    long coef_stride = (long)steps * 5 * H;
    for (int t = 0; t < steps; ++t) {
        for (int b = 0; b < B; ++b) {
            const float *xb = x + (long)b * 2 * d;
            float *xnb = xn + (long)b * 2 * d;
            for (int i = 0; i < 2 * d; ++i) xnb[i] = (xb[i] - in_shift[i]) * in_scale[i];
        }
        MATVEC_W(wt_ih, b_ih, 3 * H, 2 * d, xn, B, gi);
        MATVEC_W(wt_hh, b_hh, 3 * H, H, h, B, gh);
        gru_gates(B, H, gi, gh, h, tape ? tape + (long)t * 5 * H : NULL, coef_stride);
        matvec_t_f32(wt_out, b_out, d, H, h, B, vel);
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
 * in_scale (2d): the input normalisation's scale (its shift does not change a gradient).
 * work: at least m * (4d + 5H) floats. */
PASS_ATTR void PASS(ap_adjoint)(int m, int H, int d, int steps, int T, const float *tape, const float *seeds,
                                const WT *w_ih, const WT *w_hh, const float *w_out, const float *in_scale,
                                float *grad, float *work) {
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
        rows_axpy_f32(m, d, H, a_v, d, w_out, a_hn, H);
        /* the input path: a_x = (sum_g (a_hn c_gi_g) W_ih_g) in_scale, into a_pos (first d) and a_vel
         * (last d); each weight row is read once for all m seeds */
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
        AXPY_W(m, 3 * H, 2 * d, u, 3 * H, w_ih, ax, 2 * d);
        for (int k = 0; k < m; ++k)
            for (int i = 0; i < d; ++i) {
                a_pos[(long)k * d + i] += ax[(long)k * 2 * d + i] * in_scale[i];
                a_vel[(long)k * d + i] = ax[(long)k * 2 * d + d + i] * in_scale[d + i];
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
        AXPY_W(m, 3 * H, H, u, 3 * H, w_hh, a_h, H);
    }
}

/* A GRU over given inputs (the encoder): x (B x steps x n_in), h (B x H) in and out.
 * work: at least B * (n_in + 6H) floats. */
PASS_ATTR void PASS(ap_gru_sequence)(int B, int H, int n_in, int steps, const float *x, const WT *wt_ih,
                                     const float *b_ih, const WT *wt_hh, const float *b_hh, float *h,
                                     float *work) {
    float *xt = work, *gi = xt + (long)B * n_in, *gh = gi + (long)B * 3 * H;
    for (int t = 0; t < steps; ++t) {
        for (int b = 0; b < B; ++b)
            memcpy(xt + (long)b * n_in, x + ((long)b * steps + t) * n_in, sizeof(float) * n_in);
        MATVEC_W(wt_ih, b_ih, 3 * H, n_in, xt, B, gi);
        MATVEC_W(wt_hh, b_hh, 3 * H, H, h, B, gh);
        gru_gates(B, H, gi, gh, h, NULL, 0);
    }
}
