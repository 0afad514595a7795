// Tests for the VTK ImageData writer: the file is read back by a small independent parser of the
// XML header and the raw appended block.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include "lbm/errors.hpp"
#include "lbm/vtk.hpp"

namespace {

const int kNx = 3;
const int kNy = 4;
const int kNz = 5;
const std::size_t kPoints = static_cast<std::size_t>(kNx * kNy * kNz);

std::string temp_path(const std::string& stem) {
    const char* dir = std::getenv("TMPDIR");
    std::string base = (dir != nullptr && dir[0] != '\0') ? dir : "/tmp";
    return base + "/lbm_test_vtk_" + std::to_string(static_cast<long>(getpid())) + "_" + stem +
           ".vti";
}

bool file_exists(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return static_cast<bool>(f);
}

std::string read_all(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

// Returns the value of attribute name in the XML element that starts at pos.
std::string attribute(const std::string& text, std::size_t pos, const std::string& name) {
    const std::size_t end = text.find('>', pos);
    const std::string key = " " + name + "=\"";
    const std::size_t a = text.find(key, pos);
    if (a == std::string::npos || a > end) return std::string();
    const std::size_t b = a + key.size();
    return text.substr(b, text.find('"', b) - b);
}

std::uint64_t read_u64_le(const std::string& s, std::size_t at) {
    std::uint64_t v = 0;
    for (int i = 7; i >= 0; --i)
        v = (v << 8) | static_cast<unsigned char>(s[at + static_cast<std::size_t>(i)]);
    return v;
}

double read_f64_le(const std::string& s, std::size_t at) {
    const std::uint64_t bits = read_u64_le(s, at);
    double v;
    std::memcpy(&v, &bits, sizeof v);
    return v;
}

float read_f32_le(const std::string& s, std::size_t at) {
    std::uint32_t bits = 0;
    for (int i = 3; i >= 0; --i)
        bits = (bits << 8) | static_cast<unsigned char>(s[at + static_cast<std::size_t>(i)]);
    float v;
    std::memcpy(&v, &bits, sizeof v);
    return v;
}

struct ArrayInfo {
    std::string type;
    int components;
    std::size_t offset;
};

struct ParsedFile {
    std::string text;
    std::map<std::string, ArrayInfo> arrays;
    std::size_t appended_start;  // Index of the first byte after the '_' marker.
};

ParsedFile parse(const std::string& path) {
    ParsedFile p;
    p.text = read_all(path);
    for (std::size_t pos = p.text.find("<DataArray"); pos != std::string::npos;
         pos = p.text.find("<DataArray", pos + 1)) {
        ArrayInfo info;
        info.type = attribute(p.text, pos, "type");
        info.components = std::stoi(attribute(p.text, pos, "NumberOfComponents"));
        info.offset = static_cast<std::size_t>(std::stoull(attribute(p.text, pos, "offset")));
        EXPECT_EQ(attribute(p.text, pos, "format"), "appended");
        p.arrays[attribute(p.text, pos, "Name")] = info;
    }
    const std::size_t tag = p.text.find("<AppendedData encoding=\"raw\">");
    EXPECT_NE(tag, std::string::npos);
    p.appended_start = p.text.find('_', tag) + 1;
    return p;
}

std::vector<lbm::VtiField> make_fields() {
    lbm::VtiField rho{"rho", 1, std::vector<double>(kPoints)};
    lbm::VtiField vel{"velocity", 3, std::vector<double>(3 * kPoints)};
    for (int z = 0; z < kNz; ++z)
        for (int y = 0; y < kNy; ++y)
            for (int x = 0; x < kNx; ++x) {
                const std::size_t p = static_cast<std::size_t>(x + kNx * (y + kNy * z));
                // Values that are not exactly representable in float, to test the conversion.
                rho.data[p] = 1.0 + 0.1 * x + 0.01 * y + 0.001 * z + 1e-12;
                for (int k = 0; k < 3; ++k)
                    vel.data[3 * p + static_cast<std::size_t>(k)] =
                        (k + 1) * 1e-3 * (x - y * z) / 7.0;
            }
    return {rho, vel};
}

// Writes the test grid, reads it back and compares every value exactly.
void check_round_trip(bool single_precision) {
    const std::string path = temp_path(single_precision ? "float" : "double");
    const auto fields = make_fields();
    lbm::write_vti(path, kNx, kNy, kNz, 0.25, {0.125, -1.0, 2.5}, fields, single_precision);

    EXPECT_FALSE(file_exists(path + ".tmp")) << "a .tmp file remains";
    const ParsedFile p = parse(path);
    const std::size_t image = p.text.find("<ImageData");
    ASSERT_NE(image, std::string::npos);
    EXPECT_EQ(attribute(p.text, image, "WholeExtent"), "0 2 0 3 0 4");
    EXPECT_EQ(attribute(p.text, image, "Spacing"), "0.25 0.25 0.25");
    EXPECT_EQ(attribute(p.text, image, "Origin"), "0.125 -1 2.5");
    const std::size_t file = p.text.find("<VTKFile");
    EXPECT_EQ(attribute(p.text, file, "type"), "ImageData");
    EXPECT_EQ(attribute(p.text, file, "header_type"), "UInt64");
    EXPECT_EQ(attribute(p.text, file, "byte_order"), "LittleEndian");
    EXPECT_NE(p.text.find("<PointData"), std::string::npos);
    EXPECT_NE(p.text.find("</VTKFile>"), std::string::npos);

    const std::size_t value_size = single_precision ? 4 : 8;
    ASSERT_EQ(p.arrays.size(), fields.size());
    std::size_t mismatches = 0;
    double max_diff = 0.0;
    for (const lbm::VtiField& f : fields) {
        ASSERT_EQ(p.arrays.count(f.name), 1u) << f.name;
        const ArrayInfo& info = p.arrays.at(f.name);
        EXPECT_EQ(info.type, single_precision ? "Float32" : "Float64");
        EXPECT_EQ(info.components, f.components);
        const std::size_t at = p.appended_start + info.offset;
        ASSERT_LE(at + 8 + f.data.size() * value_size, p.text.size()) << f.name;
        const std::uint64_t nbytes = read_u64_le(p.text, at);
        EXPECT_EQ(nbytes, f.data.size() * value_size) << f.name;
        for (std::size_t i = 0; i < f.data.size(); ++i) {
            const std::size_t v_at = at + 8 + i * value_size;
            const double got = single_precision ? static_cast<double>(read_f32_le(p.text, v_at))
                                                : read_f64_le(p.text, v_at);
            const double want = single_precision
                                    ? static_cast<double>(static_cast<float>(f.data[i]))
                                    : f.data[i];
            if (got != want) ++mismatches;
            max_diff = std::max(max_diff, std::fabs(got - want));
        }
    }
    std::printf("%s: %zu mismatching values, max |read - written| = %.3e (tolerance 0, exact)\n",
                single_precision ? "Float32" : "Float64", mismatches, max_diff);
    EXPECT_EQ(mismatches, 0u);
    std::remove(path.c_str());
}

}  // namespace

TEST(Vtk, RoundTripDouble) { check_round_trip(false); }

TEST(Vtk, RoundTripFloat) { check_round_trip(true); }

TEST(Vtk, OffsetsAreContiguous) {
    const std::string path = temp_path("offsets");
    lbm::write_vti(path, kNx, kNy, kNz, 1.0, {0.0, 0.0, 0.0}, make_fields());
    const ParsedFile p = parse(path);
    EXPECT_EQ(p.arrays.at("rho").offset, 0u);
    EXPECT_EQ(p.arrays.at("velocity").offset, 8u + 8u * kPoints);
    // The appended block ends right after the last array.
    const std::size_t end = p.appended_start + 8u + 8u * kPoints + 8u + 24u * kPoints;
    ASSERT_LE(end, p.text.size());
    EXPECT_EQ(p.text.substr(end), "\n  </AppendedData>\n</VTKFile>\n");
    std::remove(path.c_str());
}

TEST(Vtk, OverwritesExistingFile) {
    const std::string path = temp_path("overwrite");
    lbm::write_vti(path, kNx, kNy, kNz, 1.0, {0.0, 0.0, 0.0}, make_fields());
    const std::vector<lbm::VtiField> one{{"only", 1, std::vector<double>(8, 2.0)}};
    lbm::write_vti(path, 2, 2, 2, 1.0, {0.0, 0.0, 0.0}, one);
    const ParsedFile p = parse(path);
    EXPECT_EQ(p.arrays.size(), 1u);
    EXPECT_EQ(p.arrays.count("only"), 1u);
    EXPECT_FALSE(file_exists(path + ".tmp"));
    std::remove(path.c_str());
}

TEST(Vtk, BadInputThrows) {
    const std::string path = temp_path("bad");
    const std::array<double, 3> o{0.0, 0.0, 0.0};
    auto expect_config = [&](const std::function<void()>& call, const std::string& needle) {
        try {
            call();
            ADD_FAILURE() << "accepted; expected ConfigError mentioning '" << needle << "'";
        } catch (const lbm::ConfigError& e) {
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
        }
    };
    auto fields = make_fields();
    expect_config([&] { lbm::write_vti(path, 0, kNy, kNz, 1.0, o, fields); }, "nx");
    expect_config([&] { lbm::write_vti(path, kNx, -1, kNz, 1.0, o, fields); }, "ny");
    expect_config([&] { lbm::write_vti(path, kNx, kNy, 0, 1.0, o, fields); }, "nz");
    expect_config([&] { lbm::write_vti(path, kNx, kNy, kNz, 0.0, o, fields); }, "spacing");
    expect_config([&] { lbm::write_vti(path, kNx, kNy, kNz, 1.0, {0.0, std::numeric_limits<double>::infinity(), 0.0}, fields); },
                  "origin");

    auto short_data = make_fields();
    short_data[1].data.pop_back();
    expect_config([&] { lbm::write_vti(path, kNx, kNy, kNz, 1.0, o, short_data); }, "velocity");

    auto empty_name = make_fields();
    empty_name[0].name.clear();
    expect_config([&] { lbm::write_vti(path, kNx, kNy, kNz, 1.0, o, empty_name); }, "name");

    auto duplicate = make_fields();
    duplicate[1] = {"rho", 1, std::vector<double>(kPoints, 0.0)};
    expect_config([&] { lbm::write_vti(path, kNx, kNy, kNz, 1.0, o, duplicate); }, "rho");

    auto two_comp = make_fields();
    two_comp[1].components = 2;
    two_comp[1].data.resize(2 * kPoints);
    expect_config([&] { lbm::write_vti(path, kNx, kNy, kNz, 1.0, o, two_comp); }, "velocity");

    EXPECT_FALSE(file_exists(path));
    EXPECT_FALSE(file_exists(path + ".tmp"));

    // An unwritable location gives std::runtime_error naming the path.
    const std::string missing = "/nonexistent_dir_for_lbm_test/out.vti";
    try {
        lbm::write_vti(missing, kNx, kNy, kNz, 1.0, o, fields);
        ADD_FAILURE() << "writing to " << missing << " succeeded";
    } catch (const lbm::ConfigError&) {
        ADD_FAILURE() << "ConfigError instead of runtime_error";
    } catch (const std::runtime_error& e) {
        std::printf("unwritable path message: %s\n", e.what());
        EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
    }
}
