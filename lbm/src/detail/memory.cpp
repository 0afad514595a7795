// The last-level cache size, from sysfs, and the memory available, from /proc/meminfo.
#include "detail/memory.hpp"

#include "lbm/format.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <unistd.h>

namespace lbm::detail {

namespace {

// The largest cache that the first CPU shares with others, from sysfs (the cache that the
// lattice's threads actually have). sysconf(_SC_LEVEL3_CACHE_SIZE) is only the fallback: glibc
// reports the level-3 cache of the whole package there, which on a virtualised slice of a
// processor is many times what its cores see.
long read_last_level_cache_bytes() {
    long best_level = 0, best = -1;
    for (int k = 0; k < 8; ++k) {
        const std::string dir = "/sys/devices/system/cpu/cpu0/cache/index" + std::to_string(k) + "/";
        std::FILE* fl = std::fopen((dir + "level").c_str(), "r");
        if (!fl) break;
        long level = 0;
        const bool ok = std::fscanf(fl, "%ld", &level) == 1;
        std::fclose(fl);
        std::FILE* fs = std::fopen((dir + "size").c_str(), "r");
        if (!fs) continue;
        long size = 0;
        char unit = 0;
        const int got = std::fscanf(fs, "%ld%c", &size, &unit);
        std::fclose(fs);
        if (!ok || got < 1 || size <= 0) continue;
        if (got == 2 && (unit == 'K' || unit == 'k')) size <<= 10;
        if (got == 2 && (unit == 'M' || unit == 'm')) size <<= 20;
        if (level > best_level) best_level = level, best = size;
    }
    if (best > 0) return best;
#ifdef _SC_LEVEL3_CACHE_SIZE
    best = sysconf(_SC_LEVEL3_CACHE_SIZE);
    if (best <= 0) best = sysconf(_SC_LEVEL2_CACHE_SIZE);
#endif
    return best > 0 ? best : 32L << 20;
}

}  // namespace

long last_level_cache_bytes() {
    static const long bytes = read_last_level_cache_bytes();
    return bytes;
}

double available_memory_bytes() {
    std::FILE* f = std::fopen("/proc/meminfo", "r");
    if (!f) return -1.0;
    char line[256];
    double bytes = -1.0;
    while (std::fgets(line, sizeof line, f)) {
        unsigned long long kb = 0;
        char unit[8] = {0};
        if (std::strncmp(line, "MemAvailable:", 13) == 0) {
            if (std::sscanf(line + 13, "%llu %7s", &kb, unit) >= 1)
                bytes = double(kb) * (unit[0] == '\0' || unit[0] == 'k' || unit[0] == 'K' ? 1024.0 : 1.0);
            break;
        }
    }
    std::fclose(f);
    return bytes;
}

const char* available_memory_source() { return "MemAvailable in /proc/meminfo"; }

std::string bytes_text(double bytes) {
    std::string exact;
    if (std::isfinite(bytes) && bytes >= 0.0 && bytes < 9e18)
        exact = std::to_string(static_cast<long long>(std::ceil(bytes)));
    else
        exact = fmt(bytes);
    return exact + " bytes (" + fmt(bytes / 1e9) + " GB)";
}

}  // namespace lbm::detail
