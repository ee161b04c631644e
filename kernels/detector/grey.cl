// SPDX-License-Identifier: MIT
// Grey conversion on the device (docs/algorithm.md section 1): grey = 0.299 R + 0.587 G + 0.114 B
// in [0, 1] from 8-bit (v / 255), 16-bit (v / 65535) or float (v as is) pixels with CHANNELS = 1
// (grey), 3 (B, G, R, as cv::imread returns) or 4 (B, G, R, A; alpha ignored).
// in:  [y * in_step + x * CHANNELS + c], elements of type PIXEL_T (in_step in elements).
// out: [(y + 2) * out_pitch + (x + 2)] for every element of the (height + 4) x out_pitch padded
//      buffer: the grey value inside the image, 0 elsewhere.
// A work-item writes 16 columns x GREY_ROWS rows of the padded buffer.
#include "detector/detector_layout.clh"

#ifndef DEPTH
#define DEPTH 0
#endif
#ifndef CHANNELS
#define CHANNELS 3
#endif
#ifndef GREY_ROWS
#define GREY_ROWS 8
#endif

#if DEPTH == 0
#define PIXEL_T uchar
#define PIXEL_SCALE (1.0f / 255.0f)
#elif DEPTH == 1
#define PIXEL_T ushort
#define PIXEL_SCALE (1.0f / 65535.0f)
#elif DEPTH == 2
#define PIXEL_T float
#define PIXEL_SCALE 1.0f
#else
#error "DEPTH must be 0 (8-bit), 1 (16-bit) or 2 (float)"
#endif
#if CHANNELS != 1 && CHANNELS != 3 && CHANNELS != 4
#error "CHANNELS must be 1, 3 or 4"
#endif

inline float GreyAt(__global const PIXEL_T* row, int x) {
#if CHANNELS == 1
  return (float)row[x] * PIXEL_SCALE;
#else
  __global const PIXEL_T* p = row + x * CHANNELS;
  // B, G, R order. The weights are applied to [0, 1] values, as docs/algorithm.md section 1 states.
  return fma(0.299f,
             (float)p[2] * PIXEL_SCALE,
             fma(0.587f, (float)p[1] * PIXEL_SCALE, 0.114f * ((float)p[0] * PIXEL_SCALE)));
#endif
}

__kernel void detector_grey(__global const PIXEL_T* in_gm,
                            const int in_step,
                            const int width,
                            const int height,
                            __global float* out_gm,
                            const int out_pitch) {
  const int px0 = get_global_id(0) * DETECTOR_COLS;  // padded column of lane 0
  const int py0 = get_global_id(1) * GREY_ROWS;      // padded row
  const int padded_rows = height + 2 * DETECTOR_GREY_PAD;
  if (px0 >= out_pitch) return;
  const int x0 = px0 - DETECTOR_GREY_PAD;
  const bool interior = x0 >= 0 && x0 + DETECTOR_COLS <= width;
  for (int r = 0; r < GREY_ROWS; ++r) {
    const int py = py0 + r;
    if (py >= padded_rows) return;
    const int y = py - DETECTOR_GREY_PAD;
    float v[DETECTOR_COLS];
    if (y < 0 || y >= height) {
      for (int l = 0; l < DETECTOR_COLS; ++l) v[l] = 0.0f;
    } else {
      __global const PIXEL_T* row = in_gm + (size_t)y * in_step;
      if (interior) {
#if CHANNELS == 1
        // One vector load and convert (the same value as GreyAt per lane).
        vstore16(convert_float16(vload16(0, row + x0)) * PIXEL_SCALE, 0, v);
#else
        for (int l = 0; l < DETECTOR_COLS; ++l) v[l] = GreyAt(row, x0 + l);
#endif
      } else {
        for (int l = 0; l < DETECTOR_COLS; ++l) {
          const int x = x0 + l;
          v[l] = (x >= 0 && x < width) ? GreyAt(row, x) : 0.0f;
        }
      }
    }
    vstore16(vload16(0, v), 0, out_gm + (size_t)py * out_pitch + px0);
  }
}
