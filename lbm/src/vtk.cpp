// Implementation of the VTK ImageData writer (see vtk.hpp for the file layout).
#include "lbm/vtk.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "lbm/errors.hpp"

namespace lbm {

namespace {

// Formats a number so that it reads back to the same double.
std::string fmt(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

// Escapes the characters that are not allowed verbatim inside an XML attribute value.
std::string xml_escape(const std::string& s) {
    std::string out;
    out.reserve(s.size());
    for (const char ch : s) {
        switch (ch) {
            case '&': out += "&amp;"; break;
            case '<': out += "&lt;"; break;
            case '>': out += "&gt;"; break;
            case '"': out += "&quot;"; break;
            case '\'': out += "&apos;"; break;
            default: out += ch; break;
        }
    }
    return out;
}

// Appends the n low bytes of bits to out, least significant byte first. Shifting instead of
// copying memory makes the output little-endian on any host.
void put_le(std::vector<char>& out, std::uint64_t bits, int n) {
    for (int i = 0; i < n; ++i) out.push_back(static_cast<char>((bits >> (8 * i)) & 0xffu));
}

void put_u64(std::vector<char>& out, std::uint64_t v) { put_le(out, v, 8); }

void put_value(std::vector<char>& out, double v, bool single_precision) {
    if (single_precision) {
        const float f = static_cast<float>(v);
        std::uint32_t bits;
        std::memcpy(&bits, &f, sizeof bits);
        put_le(out, bits, 4);
    } else {
        std::uint64_t bits;
        std::memcpy(&bits, &v, sizeof bits);
        put_le(out, bits, 8);
    }
}

void validate(int nx, int ny, int nz, double spacing, const std::array<double, 3>& origin,
              const std::vector<VtiField>& fields) {
    const char* axis_names[3] = {"nx", "ny", "nz"};
    const int sizes[3] = {nx, ny, nz};
    for (int a = 0; a < 3; ++a) {
        if (sizes[a] <= 0) {
            throw ConfigError(std::string("write_vti: ") + axis_names[a] + " = " +
                              std::to_string(sizes[a]) +
                              " is not allowed: the grid size must be an integer > 0");
        }
    }
    if (!std::isfinite(spacing) || !(spacing > 0.0)) {
        throw ConfigError("write_vti: spacing = " + fmt(spacing) +
                          " is not allowed: the grid spacing must be a finite number > 0");
    }
    for (std::size_t a = 0; a < 3; ++a) {
        if (!std::isfinite(origin[a])) {
            throw ConfigError("write_vti: origin[" + std::to_string(a) + "] = " + fmt(origin[a]) +
                              " is not allowed: the origin must be finite");
        }
    }
    const std::size_t points = static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny) *
                               static_cast<std::size_t>(nz);
    std::set<std::string> seen;
    for (std::size_t i = 0; i < fields.size(); ++i) {
        const VtiField& f = fields[i];
        if (f.name.empty()) {
            throw ConfigError("write_vti: field " + std::to_string(i) +
                              " has an empty name; every field needs a non-empty, unique name");
        }
        if (!seen.insert(f.name).second) {
            throw ConfigError("write_vti: field '" + f.name +
                              "' appears more than once; field names must be unique");
        }
        if (f.components != 1 && f.components != 3) {
            throw ConfigError("write_vti: field '" + f.name + "' has components = " +
                              std::to_string(f.components) +
                              ", which is not allowed: use 1 (scalar) or 3 (vector)");
        }
        const std::size_t expected = points * static_cast<std::size_t>(f.components);
        if (f.data.size() != expected) {
            throw ConfigError("write_vti: field '" + f.name + "' has " +
                              std::to_string(f.data.size()) + " values but the grid " +
                              std::to_string(nx) + "x" + std::to_string(ny) + "x" +
                              std::to_string(nz) + " with " + std::to_string(f.components) +
                              " component(s) needs " + std::to_string(expected));
        }
    }
}

}  // namespace

void write_vti(const std::string& path, int nx, int ny, int nz, double spacing,
               std::array<double, 3> origin, const std::vector<VtiField>& fields,
               bool single_precision) {
    validate(nx, ny, nz, spacing, origin, fields);
    // The system takes a file name up to its first NUL: the file would be written under a
    // cut name.
    const std::string rule = " is not allowed: a file name must be non-empty, without NUL characters";
    if (path.empty()) throw ConfigError("write_vti: path = ''" + rule);
    const size_t nul = path.find('\0');
    if (nul != std::string::npos) {
        std::string shown;  // the NULs written as \0
        for (const char ch : path) shown += ch == '\0' ? std::string("\\0") : std::string(1, ch);
        throw ConfigError("write_vti: path = '" + shown + "' (a NUL character at position " +
                          std::to_string(nul) + " of " + std::to_string(path.size()) +
                          "; the system would write to '" +
                          path.substr(0, nul) + "')" + rule);
    }

    const std::uint64_t value_size = single_precision ? 4u : 8u;
    const char* type_name = single_precision ? "Float32" : "Float64";
    const std::string extent = "0 " + std::to_string(nx - 1) + " 0 " + std::to_string(ny - 1) +
                               " 0 " + std::to_string(nz - 1);

    // The first scalar and the first vector field are marked as the active attributes.
    std::string active;
    for (const VtiField& f : fields) {
        if (f.components == 1) {
            active += " Scalars=\"" + xml_escape(f.name) + "\"";
            break;
        }
    }
    for (const VtiField& f : fields) {
        if (f.components == 3) {
            active += " Vectors=\"" + xml_escape(f.name) + "\"";
            break;
        }
    }

    std::string header;
    header += "<?xml version=\"1.0\"?>\n";
    header += "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" "
              "header_type=\"UInt64\">\n";
    header += "  <ImageData WholeExtent=\"" + extent + "\" Origin=\"" + fmt(origin[0]) + " " +
              fmt(origin[1]) + " " + fmt(origin[2]) + "\" Spacing=\"" + fmt(spacing) + " " +
              fmt(spacing) + " " + fmt(spacing) + "\">\n";
    header += "    <Piece Extent=\"" + extent + "\">\n";
    header += "      <PointData" + active + ">\n";
    std::uint64_t offset = 0;
    for (const VtiField& f : fields) {
        header += "        <DataArray type=\"" + std::string(type_name) + "\" Name=\"" +
                  xml_escape(f.name) + "\" NumberOfComponents=\"" + std::to_string(f.components) +
                  "\" format=\"appended\" offset=\"" + std::to_string(offset) + "\"/>\n";
        offset += 8u + value_size * static_cast<std::uint64_t>(f.data.size());
    }
    header += "      </PointData>\n";
    header += "      <CellData>\n      </CellData>\n";
    header += "    </Piece>\n";
    header += "  </ImageData>\n";
    header += "  <AppendedData encoding=\"raw\">\n   _";

    const std::string tmp = path + ".tmp";
    {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        if (!out) {
            throw std::runtime_error("write_vti: cannot open '" + tmp + "' for writing (target '" +
                                     path + "')");
        }
        out.write(header.data(), static_cast<std::streamsize>(header.size()));

        // Values are converted in chunks to keep the temporary buffer small for large grids.
        const std::size_t chunk = 1u << 16;
        std::vector<char> buf;
        buf.reserve(chunk * 8u);
        for (const VtiField& f : fields) {
            buf.clear();
            put_u64(buf, value_size * static_cast<std::uint64_t>(f.data.size()));
            out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
            for (std::size_t begin = 0; begin < f.data.size(); begin += chunk) {
                const std::size_t end = std::min(f.data.size(), begin + chunk);
                buf.clear();
                for (std::size_t i = begin; i < end; ++i) put_value(buf, f.data[i], single_precision);
                out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
            }
        }
        const std::string footer = "\n  </AppendedData>\n</VTKFile>\n";
        out.write(footer.data(), static_cast<std::streamsize>(footer.size()));
        out.flush();
        if (!out) {
            out.close();
            std::remove(tmp.c_str());
            throw std::runtime_error("write_vti: writing '" + tmp + "' failed (target '" + path +
                                     "')");
        }
        out.close();
        if (out.fail()) {
            std::remove(tmp.c_str());
            throw std::runtime_error("write_vti: closing '" + tmp + "' failed (target '" + path +
                                     "')");
        }
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        std::remove(tmp.c_str());
        throw std::runtime_error("write_vti: cannot rename '" + tmp + "' to '" + path + "'");
    }
}

}  // namespace lbm
