// SPDX-License-Identifier: MIT
// Stability score SS (lambda) and repeatability RS of keypoints under m homographies
// (docs/algorithm.md section 5). Keypoints are processed VEC at a time in vector lanes ("slots"),
// so every lane of a work-item applies the same homography with the same (broadcast) weights.
// windows:  [((block * WIN + y) * WIN + x) * VEC + lane]   keypoint-centred image windows
// tables:   sample offsets [j * Q2 + i] (pixels in a window), weights float4 [j * Q2 + i],
//           fractions float2 [j], displacements float4 (ex, ey, repeated, 0) [j * NMS2 + idx]
// partial:  [((chunk * 4 + q) * num_slots) + slot], q = sum ex^2, ey^2, ex ey, repeated count

#ifndef VEC
#define VEC 16
#endif
#ifndef NMS
#define NMS 5
#endif
#ifndef BORDER
#define BORDER 2
#endif
#ifndef DEBUG_OUT
#define DEBUG_OUT 0
#endif

#if NMS < 1 || (NMS % 2) == 0
#error "NMS must be odd and >= 1"
#endif
#if BORDER < 1
#error "BORDER must be >= 1 (the central window's derivatives must lie inside the patch)"
#endif
#if VEC != 1 && VEC != 2 && VEC != 4 && VEC != 8 && VEC != 16
#error "VEC must be 1, 2, 4, 8 or 16"
#endif

#define P (NMS + 2 * BORDER)  // patch size p
#define Q (P + 1)             // the (p + 2)-grid rows/columns one bilinear pass reads
#define Q2 (Q * Q)
#define NMS2 (NMS * NMS)
#define D0 (BORDER - 1)  // first patch row/column whose derivatives the window reads
#define DN (NMS + 2)     // rows/columns of derivatives needed

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#if VEC == 1
typedef float floatv;
typedef int intv;
#define VLOAD(o, p) ((p)[(o)])
#define VSTORE(v, o, p) ((p)[(o)] = (v))
#else
typedef CAT(float, VEC) floatv;
typedef CAT(int, VEC) intv;
#define VLOAD(o, p) CAT(vload, VEC)((o), (p))
#define VSTORE(v, o, p) CAT(vstore, VEC)((v), (o), (p))
#endif

// Copies a WIN x WIN window centred on each keypoint's pixel (zero outside its image) into the
// lane-interleaved layout above. Global (WIN, num_blocks): one window row of VEC keypoints per
// work-item, written contiguously. keypoints: int4 (image, col, row, 0); images: int4 (offset
// into pixels, width, height, 0); slots >= num_keypoints are zero-filled.
__kernel void stability_extract_windows(__global const float* pixels_gm,
                                        __global const int4* images_gm,
                                        __global const int4* keypoints_gm,
                                        const int num_keypoints,
                                        const int radius,
                                        __global float* windows_gm) {
  const int y = get_global_id(0);
  const int block = get_global_id(1);
  const int win = 2 * radius + 1;
  if (y >= win) return;
  __global float* out = windows_gm + ((size_t)block * win + y) * win * VEC;
  for (int lane = 0; lane < VEC; ++lane) {
    const int slot = block * VEC + lane;
    int4 kp = (int4)(0, 0, -1 - 2 * radius, 0);  // padding slot: every row outside
    if (slot < num_keypoints) kp = keypoints_gm[slot];
    const int4 im = images_gm[kp.x];
    const int row = kp.z - radius + y;
    const bool row_in = row >= 0 && row < im.z;
    __global const float* src = pixels_gm + im.x + (size_t)(row_in ? row : 0) * im.y;
    const int col0 = kp.y - radius;
    for (int x = 0; x < win; ++x) {
      const int col = col0 + x;
      out[x * VEC + lane] = (row_in && col >= 0 && col < im.y) ? src[col] : 0.0f;
    }
  }
}

// One work-item: VEC keypoint slots (block) x the homographies of one chunk. For each
// homography: stage 1 samples the Q x Q grid points (the (p + 2)-grid around floor(H c) + 0.5
// mapped back by H^-1; offsets and bilinear weights are per-homography tables), stage 2
// resamples it at the fractional offset H c - floor(H c) - 0.5 to the p x p patch, then the
// Shi-Tomasi score (docs/algorithm.md section 2) of the central NMS x NMS pixels, their argmax
// (strict >, raster order: the first maximum wins) and the displacement table entry of that
// position. Global (num_blocks, num_chunks).
__kernel void stability_displacements(__global const float* windows_gm,
                                      const int radius,
                                      __global const int* sample_offsets_gm,
                                      __global const float4* sample_weights_gm,
                                      __global const float2* fractions_gm,
                                      __global const float4* displacements_gm,
                                      const int num_homographies,
                                      const int homographies_per_chunk,
                                      __global float* partial_gm,
                                      __global uchar* argmax_gm,
                                      __global float* patches_gm) {
  const int block = get_global_id(0);
  const int chunk = get_global_id(1);
  const int num_blocks = get_global_size(0);
  const int num_slots = num_blocks * VEC;
  const int win = 2 * radius + 1;
  __global const float* window = windows_gm + (size_t)block * win * win * VEC;

  // Gaussian window of docs/algorithm.md section 2, separable: exp(-u^2 / 4) normalised per axis.
  const float g_side = 0.77880078307f / (1.0f + 2.0f * 0.77880078307f);
  const float g_mid = 1.0f / (1.0f + 2.0f * 0.77880078307f);

  floatv sum_xx = 0.0f, sum_yy = 0.0f, sum_xy = 0.0f, sum_rep = 0.0f;
  const int j_begin = chunk * homographies_per_chunk;
  const int j_end = min(num_homographies, j_begin + homographies_per_chunk);
  for (int j = j_begin; j < j_end; ++j) {
    __global const int* offsets = sample_offsets_gm + j * Q2;
    __global const float4* weights = sample_weights_gm + j * Q2;
    const float2 frac = fractions_gm[j];

    // Stages 1 and 2 (horizontal half): rows of the grid, then the x-interpolation.
    floatv hx[Q][P];
#pragma unroll
    for (int r = 0; r < Q; ++r) {
      floatv row[Q];
#pragma unroll
      for (int s = 0; s < Q; ++s) {
        const int o = offsets[r * Q + s];
        const float4 w = weights[r * Q + s];
        floatv v = w.x * VLOAD(o, window);
        v = fma((floatv)w.y, VLOAD(o + 1, window), v);
        v = fma((floatv)w.z, VLOAD(o + win, window), v);
        row[s] = fma((floatv)w.w, VLOAD(o + win + 1, window), v);
      }
#pragma unroll
      for (int s = 0; s < P; ++s) hx[r][s] = fma((floatv)frac.x, row[s + 1] - row[s], row[s]);
    }
    // Stage 2 (vertical half): the p x p patch centred on the warped keypoint.
    floatv patch[P][P];
#pragma unroll
    for (int t = 0; t < P; ++t) {
#pragma unroll
      for (int s = 0; s < P; ++s)
        patch[t][s] = fma((floatv)frac.y, hx[t + 1][s] - hx[t][s], hx[t][s]);
    }
#if DEBUG_OUT
    for (int lane = 0; lane < VEC; ++lane) {
      __global float* dst =
          patches_gm + ((size_t)(block * VEC + lane) * num_homographies + j) * P * P;
      for (int t = 0; t < P; ++t) {
        for (int s = 0; s < P; ++s) {
#if VEC == 1
          dst[t * P + s] = patch[t][s];
#else
          float tmp[VEC];
          VSTORE(patch[t][s], 0, tmp);
          dst[t * P + s] = tmp[lane];
#endif
        }
      }
    }
#endif

    // Derivatives (docs/algorithm.md section 2 Dx, Dy) on rows/columns D0 .. D0 + DN - 1, all
    // inside the patch.
    floatv ixx[DN][DN], iyy[DN][DN], ixy[DN][DN];
#pragma unroll
    for (int a = 0; a < DN; ++a) {
#pragma unroll
      for (int b = 0; b < DN; ++b) {
        const int t = D0 + a, s = D0 + b;
        const floatv dx_up = patch[t - 1][s + 1] - patch[t - 1][s - 1];
        const floatv dx_mid = patch[t][s + 1] - patch[t][s - 1];
        const floatv dx_dn = patch[t + 1][s + 1] - patch[t + 1][s - 1];
        const floatv dy_l = patch[t + 1][s - 1] - patch[t - 1][s - 1];
        const floatv dy_mid = patch[t + 1][s] - patch[t - 1][s];
        const floatv dy_r = patch[t + 1][s + 1] - patch[t - 1][s + 1];
        const floatv gx = fma((floatv)0.5f, dx_up + dx_dn, dx_mid);
        const floatv gy = fma((floatv)0.5f, dy_l + dy_r, dy_mid);
        ixx[a][b] = gx * gx;
        iyy[a][b] = gy * gy;
        ixy[a][b] = gx * gy;
      }
    }
    // Window, horizontal pass on DN rows x NMS columns.
    floatv hxx[DN][NMS], hyy[DN][NMS], hxy[DN][NMS];
#pragma unroll
    for (int a = 0; a < DN; ++a) {
#pragma unroll
      for (int b = 0; b < NMS; ++b) {
        hxx[a][b] = fma((floatv)g_side, ixx[a][b] + ixx[a][b + 2], g_mid * ixx[a][b + 1]);
        hyy[a][b] = fma((floatv)g_side, iyy[a][b] + iyy[a][b + 2], g_mid * iyy[a][b + 1]);
        hxy[a][b] = fma((floatv)g_side, ixy[a][b] + ixy[a][b + 2], g_mid * ixy[a][b + 1]);
      }
    }
    // Vertical pass, smallest eigenvalue, running argmax in raster order.
    floatv best = -INFINITY;
    intv best_idx = 0;
#pragma unroll
    for (int a = 0; a < NMS; ++a) {
#pragma unroll
      for (int b = 0; b < NMS; ++b) {
        const floatv sa = fma((floatv)g_side, hxx[a][b] + hxx[a + 2][b], g_mid * hxx[a + 1][b]);
        const floatv sc = fma((floatv)g_side, hyy[a][b] + hyy[a + 2][b], g_mid * hyy[a + 1][b]);
        const floatv sb = fma((floatv)g_side, hxy[a][b] + hxy[a + 2][b], g_mid * hxy[a + 1][b]);
        const floatv diff = sa - sc;
        // (tr - sqrt(tr^2 - 4 det)) / 2 with the discriminant in its cancellation-free form.
        const floatv score = 0.5f * ((sa + sc) - sqrt(fma(diff, diff, 4.0f * sb * sb)));
        const intv better = score > best;
        best = select(best, score, better);
        best_idx = select(best_idx, (intv)(a * NMS + b), better);
      }
    }

    // Displacement of the re-detected point (table: H^-1 (w + offset) - c), accumulated.
    __global const float4* disp = displacements_gm + j * NMS2;
#if VEC == 1
    const float4 e = disp[best_idx];
    sum_xx = fma(e.x, e.x, sum_xx);
    sum_yy = fma(e.y, e.y, sum_yy);
    sum_xy = fma(e.x, e.y, sum_xy);
    sum_rep += e.z;
#if DEBUG_OUT
    argmax_gm[(size_t)block * num_homographies + j] = (uchar)best_idx;
#endif
#else
    int idx[VEC];
    float ex[VEC], ey[VEC], er[VEC];
    VSTORE(best_idx, 0, idx);
#pragma unroll
    for (int lane = 0; lane < VEC; ++lane) {
      const float4 e = disp[idx[lane]];
      ex[lane] = e.x;
      ey[lane] = e.y;
      er[lane] = e.z;
#if DEBUG_OUT
      argmax_gm[(size_t)(block * VEC + lane) * num_homographies + j] = (uchar)idx[lane];
#endif
    }
    const floatv vx = VLOAD(0, ex);
    const floatv vy = VLOAD(0, ey);
    sum_xx = fma(vx, vx, sum_xx);
    sum_yy = fma(vy, vy, sum_yy);
    sum_xy = fma(vx, vy, sum_xy);
    sum_rep += VLOAD(0, er);
#endif
  }
  __global float* out = partial_gm + (size_t)chunk * 4 * num_slots;
  VSTORE(sum_xx, block, out);
  VSTORE(sum_yy, block, out + num_slots);
  VSTORE(sum_xy, block, out + 2 * num_slots);
  VSTORE(sum_rep, block, out + 3 * num_slots);
}

// Sums the chunks in order (deterministic), Sigma = sums / m, lambda = its largest eigenvalue,
// RS = repeated count / m. Global (num_keypoints rounded up); lambda, rs: [keypoint].
__kernel void stability_finalize(__global const float* partial_gm,
                                 const int num_slots,
                                 const int num_chunks,
                                 const int num_keypoints,
                                 const int num_homographies,
                                 __global float* lambda_gm,
                                 __global float* rs_gm) {
  const int k = get_global_id(0);
  if (k >= num_keypoints) return;
  float xx = 0.0f, yy = 0.0f, xy = 0.0f, rep = 0.0f;
  for (int c = 0; c < num_chunks; ++c) {
    __global const float* part = partial_gm + (size_t)c * 4 * num_slots + k;
    xx += part[0];
    yy += part[num_slots];
    xy += part[2 * num_slots];
    rep += part[3 * num_slots];
  }
  const float inv_m = 1.0f / (float)num_homographies;
  xx *= inv_m;
  yy *= inv_m;
  xy *= inv_m;
  const float half_diff = 0.5f * (xx - yy);
  lambda_gm[k] = 0.5f * (xx + yy) + sqrt(fma(half_diff, half_diff, xy * xy));
  rs_gm[k] = rep * inv_m;
}
