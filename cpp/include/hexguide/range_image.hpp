// The free-space evidence of one scan: how far the rays reached, by direction from the sensor.
//
// Returns are binned by azimuth and by the tangent of their elevation as seen from the sensor
// (any beam layout: the bins are not the beams), keeping the shortest horizontal range per bin.
// A vertical column of space (a grid cell from one height to another) was seen through when a
// bin whose rays cross the column below its top reached clearly beyond it: those rays would have
// stopped at the column had anything filled it. This is the 2.5-D form of the ray clearing of
// costmap voxel layers, at a cost that depends on the columns asked about, not on the rays.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace hexguide {

struct RangeImageLayout {
  int azimuth_bins = 512;  // over the full turn
  // tan(elevation) range covered, about -31 to +3 degrees: steeper rays meet the ground within
  // the robot's footprint, and the lowest part of a column (up to the sensor's height), which
  // is what the map asks about, is crossed only by rays at or below the horizon.
  double min_tan = -0.6;
  double max_tan = 0.05;
  int elevation_bins = 70;  // about 0.54 degrees each near the horizon
};

class RangeImage {
 public:
  explicit RangeImage(const RangeImageLayout& layout = {});

  // Rebins a scan: `n` world points (x, y, z at xyz[3 i + 0..2]) seen from the sensor at
  // (sx, sy, sz). Non-finite points are skipped.
  void build(const float* xyz, std::size_t n, double sx, double sy, double sz);

  // Whether the column over the cell centred at (x, y), of half-diagonal `half`, from height
  // `bottom` to `top`, was seen through: some bin of rays crossing it between those heights
  // reached `margin` beyond its far side, and none of them ended inside it.
  bool seen_through(double x, double y, double half, double bottom, double top,
                    double margin) const;

  // The return of the last build that set bin (row, col), or -1: rows go from the steepest
  // downward elevation up, so along a column consecutive returns are consecutive rings.
  std::int32_t nearest(int row, int col) const {
    return bins_image_[static_cast<std::size_t>(row) * layout_.azimuth_bins + col].index;
  }
  // The last build's returns relative to the sensor, x and y of each (structure of arrays).
  const float* offsets_x() const { return soa_.data(); }
  const float* offsets_y() const { return soa_.data() + bins_.size(); }
  // Horizontal range of return i of the last build.
  float range(std::int32_t i) const { return ranges_[static_cast<std::size_t>(i)]; }
  const RangeImageLayout& layout() const { return layout_; }
  // The row of elevation tangent t (may be outside 0..elevation_bins - 1).
  int row_of(double t) const {
    return static_cast<int>(std::floor((t - layout_.min_tan) * tan_scale_));
  }

  double sensor_x() const { return sx_; }
  double sensor_y() const { return sy_; }
  double sensor_z() const { return sz_; }
  bool empty() const { return empty_; }
  void clear();

 private:
  int azimuth_bin(double dx, double dy) const;
  RangeImageLayout layout_;
  double tan_scale_;
  // [elevation bin][azimuth bin]: the shortest return's horizontal range and its index (-1:
  // no return), side by side so that a scatter touches one cache line.
  struct Bin {
    float range = 0.0f;
    std::int32_t index = -1;
  };
  std::vector<Bin> bins_image_;
  std::vector<std::int32_t> used_;  // bins set since the last clear: the first used_count_
  std::size_t used_count_ = 0;
  std::vector<std::int32_t> bins_;  // per return of the last build (workspace)
  std::vector<float> ranges_;
  std::vector<float> soa_;
  double sx_ = 0.0;
  double sy_ = 0.0;
  double sz_ = 0.0;
  bool empty_ = true;
};

}  // namespace hexguide
