// Gradient and binarisation of the elevation grid (the matrices S and G of the paper's eq. 24).
//
// Gradient scale: s = hypot(Kx * Q, Ky * Q) / (8 res) with the 3x3 Sobel kernels
// Kx = [-1 0 1; -2 0 2; -1 0 1], Ky = Kx^T, so a plane z = a x + b y gives s = hypot(a, b): a
// slope in metres per metre, independent of the resolution. This equals
//   np.hypot(scipy.ndimage.sobel(Q, axis=0), scipy.ndimage.sobel(Q, axis=1)) / (8 res)
// wherever the 3x3 stencil holds no NaN; at the grid border the edge cell is repeated, which is
// what scipy's default mode="reflect" does for a 3x3 stencil.
//
// Unknown (NaN) cells: a stencil that touches one, or a cell that is itself unknown, gives NaN,
// i.e. no gradient evidence; unknown is never read as ground. Binarisation is eq. 24 read as the
// paper's text defines its operator, a logical OR:
//   g = (q > q_th) OR (s > s_th),
// and NaN compares false; an unknown cell (q NaN) is never an obstacle, even if a caller passes
// a finite gradient for it.
#pragma once

#include <cstddef>

#include "hexguide/elevation_grid.hpp"

namespace hexguide {

// `gradient` must have the shape of `elevation`; resolution must be finite, > 0 and large enough
// that the float scale 1 / (8 resolution) is finite (about 4e-40).
void sobel_gradient(const ConstElevationRef& elevation, double resolution, ElevationRef gradient);

// Writes 1 where eq. 24 holds, else 0; returns the number of obstacle cells.
std::size_t binarize(const ConstElevationRef& elevation, const ConstElevationRef& gradient,
                     float q_th, float s_th, BinaryRef binary);

// Gradient and binarisation in one pass over the grid, as the per-frame pipeline needs them.
std::size_t gradient_and_binarize(const ConstElevationRef& elevation, double resolution, float q_th,
                                  float s_th, ElevationRef gradient, BinaryRef binary);

}  // namespace hexguide
