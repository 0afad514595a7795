// Writer for VTK XML ImageData files (.vti) that ParaView and VisIt read directly.
//
// Each lattice cell becomes one point of the image, so fields are written as point data and the
// origin is the position of the centre of the first cell. The arrays are stored in the appended
// section with raw binary encoding: every array is preceded by a UInt64 byte count, and all
// numbers are little-endian regardless of the host.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace lbm {

// One field on the grid. data holds nx*ny*nz*components values; the point index is
// p = x + nx*(y + ny*z) (fastest in x) and components are interleaved, data[p*components + k].
struct VtiField {
    std::string name;
    int components;  // 1 for a scalar field, 3 for a vector field.
    std::vector<double> data;
};

// Writes the fields to path as a VTK ImageData file with nx*ny*nz points, the given spacing (the
// same on all axes) and origin. Values are stored as Float64, or as Float32 when
// single_precision is true. The file is written to path + ".tmp" first and then renamed, so a
// reader never sees a partial file. Throws ConfigError for bad input (non-positive sizes or
// spacing, non-finite origin, data size not matching, empty or duplicate names, components other
// than 1 or 3, an empty path or one with a NUL character) and std::runtime_error naming the path
// when the file cannot be written.
void write_vti(const std::string& path, int nx, int ny, int nz, double spacing,
               std::array<double, 3> origin, const std::vector<VtiField>& fields,
               bool single_precision = false);

}  // namespace lbm
