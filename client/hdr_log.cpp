// hdr_log: HdrHistogram's V2 encoding and interval log, as HdrHistogram_c's
// src/hdr_histogram_log.c and src/hdr_encoding.c write and read them.
#include "hdr_log.hpp"

#include <zlib.h>

#include <bit>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <sstream>
#include <stdexcept>

namespace fflight::client {

namespace {

constexpr std::uint32_t encoding_cookie = 0x1c849303 | 0x10;     // V2, word size 1: ZigZag LEB128
constexpr std::uint32_t compression_cookie = 0x1c849304 | 0x10;  // the same, deflated
constexpr std::size_t header_bytes = 40;
constexpr std::uint64_t an_hour_ns = 3'600'000'000'000;

void put32(std::vector<std::uint8_t>& out, std::uint32_t v) {
    for (int shift = 24; shift >= 0; shift -= 8) out.push_back(static_cast<std::uint8_t>(v >> shift));
}
void put64(std::vector<std::uint8_t>& out, std::uint64_t v) {
    for (int shift = 56; shift >= 0; shift -= 8) out.push_back(static_cast<std::uint8_t>(v >> shift));
}
std::uint64_t get(const std::vector<std::uint8_t>& in, std::size_t at, int bytes) {
    std::uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v = (v << 8) | in[at + static_cast<std::size_t>(i)];
    return v;
}

// HdrHistogram's LEB128: seven bits a byte, the ninth byte whole (8 bits).
void put_zigzag(std::vector<std::uint8_t>& out, std::int64_t signed_value) {
    auto v = static_cast<std::uint64_t>(signed_value);
    v = (v << 1) ^ (0 - (v >> 63));
    for (int i = 0; i < 8; ++i) {
        if (v >> 7 == 0) {
            out.push_back(static_cast<std::uint8_t>(v));
            return;
        }
        out.push_back(static_cast<std::uint8_t>((v & 0x7f) | 0x80));
        v >>= 7;
    }
    out.push_back(static_cast<std::uint8_t>(v));
}

std::int64_t get_zigzag(const std::vector<std::uint8_t>& in, std::size_t& at, std::size_t end) {
    std::uint64_t v = 0;
    for (int i = 0; i < 9; ++i) {
        if (at >= end) throw std::runtime_error("a histogram's counts are truncated");
        const std::uint64_t byte = in[at++];
        if (i == 8) {
            v |= byte << 56;
            break;
        }
        v |= (byte & 0x7f) << (7 * i);
        if (!(byte & 0x80)) break;
    }
    return static_cast<std::int64_t>((v >> 1) ^ (0 - (v & 1)));
}

}  // namespace

std::vector<std::uint8_t> hdr_encode(const histogram& h) {
    const std::size_t limit = h.count() ? histogram::index_of(h.max()) + 1 : 1;
    std::vector<std::uint8_t> counts;
    for (std::size_t i = 0; i < limit;) {
        const std::uint64_t n = h.count_at(i++);
        if (n == 0) {
            std::int64_t zeros = 1;
            while (i < limit && h.count_at(i) == 0) ++zeros, ++i;
            put_zigzag(counts, -zeros);
        } else {
            put_zigzag(counts, static_cast<std::int64_t>(n));
        }
    }
    std::vector<std::uint8_t> out;
    put32(out, encoding_cookie);
    put32(out, static_cast<std::uint32_t>(counts.size()));
    put32(out, 0);  // normalizing index offset
    put32(out, 2);  // significant digits
    put64(out, 1);  // lowest discernible value
    put64(out, std::max(an_hour_ns, h.max()));
    put64(out, std::bit_cast<std::uint64_t>(1.0));  // conversion ratio
    out.insert(out.end(), counts.begin(), counts.end());
    return out;
}

std::string hdr_encode_compressed_base64(const histogram& h) {
    const std::vector<std::uint8_t> encoded = hdr_encode(h);
    uLongf length = compressBound(static_cast<uLong>(encoded.size()));
    std::vector<std::uint8_t> out(8 + length);
    if (compress(out.data() + 8, &length, encoded.data(), static_cast<uLong>(encoded.size())) != Z_OK)
        throw std::runtime_error("zlib could not compress a histogram");
    out.resize(8 + length);
    std::vector<std::uint8_t> head;
    put32(head, compression_cookie);
    put32(head, static_cast<std::uint32_t>(length));
    std::copy(head.begin(), head.end(), out.begin());
    return base64_encode(out);
}

namespace {

std::vector<std::uint8_t> inflate_all(const std::uint8_t* data, std::size_t size) {
    z_stream strm{};
    if (inflateInit(&strm) != Z_OK) throw std::runtime_error("zlib's inflateInit failed");
    strm.next_in = const_cast<Bytef*>(data);
    strm.avail_in = static_cast<uInt>(size);
    std::vector<std::uint8_t> out;
    std::uint8_t buffer[16384];
    int rc = Z_OK;
    while (rc == Z_OK) {
        strm.next_out = buffer;
        strm.avail_out = sizeof buffer;
        rc = inflate(&strm, Z_NO_FLUSH);
        out.insert(out.end(), buffer, buffer + (sizeof buffer - strm.avail_out));
        if (out.size() > (std::size_t{64} << 20)) rc = Z_DATA_ERROR;
    }
    inflateEnd(&strm);
    if (rc != Z_STREAM_END) throw std::runtime_error("a histogram's zlib data is corrupt or truncated");
    return out;
}

}  // namespace

histogram hdr_decode_compressed_base64(std::string_view text) {
    const std::vector<std::uint8_t> bytes = base64_decode(text);
    if (bytes.size() < 8 || (get(bytes, 0, 4) & ~0xf0u) != 0x1c849304)
        throw std::runtime_error("not an HdrHistogram V2 compressed histogram (its cookie)");
    const std::uint64_t length = get(bytes, 4, 4);
    if (length > bytes.size() - 8) throw std::runtime_error("a histogram is shorter than its header says");
    const std::vector<std::uint8_t> in = inflate_all(bytes.data() + 8, length);
    if (in.size() < header_bytes || (get(in, 0, 4) & ~0xf0u) != 0x1c849303 || (get(in, 0, 4) & 0xf0u) != 0x10)
        throw std::runtime_error("not an HdrHistogram V2 histogram encoding (its cookie)");
    const std::uint64_t payload = get(in, 4, 4);
    if (get(in, 8, 4) != 0) throw std::runtime_error("a histogram with a normalizing index offset");
    if (get(in, 12, 4) != 2 || get(in, 16, 8) != 1)
        throw std::runtime_error("a histogram of " + std::to_string(get(in, 12, 4)) +
                                 " significant digits and lowest discernible value " + std::to_string(get(in, 16, 8)) +
                                 " (fflight's have 2 and 1)");
    if (std::bit_cast<double>(get(in, 32, 8)) != 1.0) throw std::runtime_error("a histogram with a conversion ratio");
    if (payload > in.size() - header_bytes) throw std::runtime_error("a histogram's counts are truncated");
    histogram h;
    std::size_t at = header_bytes, index = 0;
    const std::size_t end = header_bytes + payload;
    while (at < end) {
        const std::int64_t v = get_zigzag(in, at, end);
        const std::uint64_t run = v < 0 ? 0 - static_cast<std::uint64_t>(v) : 1;
        if (index + run > histogram::bucket_count) throw std::runtime_error("a histogram has more buckets than 2^64");
        if (v < 0)
            index += run;
        else
            h.add_at(index++, static_cast<std::uint64_t>(v));
    }
    return h;
}

std::string base64_encode(const std::vector<std::uint8_t>& bytes) {
    static constexpr char alphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (std::size_t i = 0; i < bytes.size(); i += 3) {
        const std::size_t n = std::min<std::size_t>(3, bytes.size() - i);
        std::uint32_t v = static_cast<std::uint32_t>(bytes[i]) << 16;
        if (n > 1) v |= static_cast<std::uint32_t>(bytes[i + 1]) << 8;
        if (n > 2) v |= bytes[i + 2];
        for (std::size_t k = 0; k < 4; ++k) out += k <= n ? alphabet[(v >> (18 - 6 * k)) & 63] : '=';
    }
    return out;
}

std::vector<std::uint8_t> base64_decode(std::string_view text) {
    if (text.size() % 4 != 0) throw std::runtime_error("bad base64: its length is not a multiple of 4");
    std::vector<std::uint8_t> out;
    for (std::size_t i = 0; i < text.size(); i += 4) {
        std::uint32_t v = 0;
        int pad = 0;
        for (std::size_t k = 0; k < 4; ++k) {
            const char c = text[i + k];
            int d = -1;
            if (c >= 'A' && c <= 'Z') d = c - 'A';
            if (c >= 'a' && c <= 'z') d = c - 'a' + 26;
            if (c >= '0' && c <= '9') d = c - '0' + 52;
            if (c == '+') d = 62;
            if (c == '/') d = 63;
            if (c == '=' && i + 4 == text.size() && k >= 2) d = 0, ++pad;
            if (d < 0 || (pad && c != '=')) throw std::runtime_error("bad base64: '" + std::string(1, c) + "'");
            v = (v << 6) | static_cast<std::uint32_t>(d);
        }
        out.push_back(static_cast<std::uint8_t>(v >> 16));
        if (pad < 2) out.push_back(static_cast<std::uint8_t>(v >> 8));
        if (pad < 1) out.push_back(static_cast<std::uint8_t>(v));
    }
    return out;
}

packed_histogram packed_histogram::pack(const histogram& h) {
    return {hdr_encode_compressed_base64(h), h.count(), h.min(), h.max(), h.sum()};
}

histogram packed_histogram::unpack() const {
    histogram h = hdr_decode_compressed_base64(encoded);
    if (h.count()) h.set_exact(min, max, sum);
    return h;
}

void write_hlog(std::ostream& out, const hlog& log) {
    const auto seconds = static_cast<std::time_t>(log.start_time);
    std::tm tm{};
    gmtime_r(&seconds, &tm);
    char date[64], line[256];
    std::strftime(date, sizeof date, "%a %b %d %H:%M:%S UTC %Y", &tm);
    out << "#[Histogram log format version 1.3]\n";
    std::snprintf(line, sizeof line, "#[StartTime: %.3f (seconds since epoch), %s]\n", log.start_time, date);
    out << line;
    std::snprintf(line, sizeof line, "#[BaseTime: %.3f (seconds since epoch)]\n", log.start_time);
    out << line;
    out << "#[fflight: values in nanoseconds; Interval_Max in milliseconds (max value unit ratio 1e6)]\n";
    for (const auto& [key, value] : log.fields) out << "#[fflight " << key << ": " << value << "]\n";
    for (std::size_t i = 0; i < log.entries.size(); ++i) {
        const packed_histogram& h = log.entries[i].h;
        out << "#[fflight exact " << i << ": min " << h.min << " max " << h.max << " sum " << h.sum << "]\n";
    }
    out << "\"StartTimestamp\",\"Interval_Length\",\"Interval_Max\",\"Interval_Compressed_Histogram\"\n";
    for (const auto& e : log.entries) {
        std::snprintf(line, sizeof line, "Tag=%s,%.3f,%.3f,%.6f,", e.tag.c_str(), e.start_s, e.length_s,
                      static_cast<double>(e.h.max) / 1e6);
        out << line << e.h.encoded << "\n";
    }
}

namespace {

// "#[fflight KEY: VALUE]" into fields; "#[fflight exact I: min A max B sum C]" into exact.
void read_comment(const std::string& line, hlog& log, std::map<std::size_t, std::string>& exact) {
    double t = 0;
    if (std::sscanf(line.c_str(), "#[StartTime: %lf", &t) == 1) log.start_time = t;
    const std::string prefix = "#[fflight ";
    if (line.rfind(prefix, 0) != 0 || line.back() != ']') return;
    const std::size_t colon = line.find(": ", prefix.size());
    if (colon == std::string::npos) return;
    const std::string key = line.substr(prefix.size(), colon - prefix.size());
    const std::string value = line.substr(colon + 2, line.size() - colon - 3);
    if (key.rfind("exact ", 0) == 0) try {
            exact[std::stoul(key.substr(6))] = value;
        } catch (const std::logic_error&) {
            throw std::runtime_error("a bad '" + line + "' line");
        }
    else
        log.fields[key] = value;
}

}  // namespace

hlog read_hlog(std::istream& in) {
    hlog log;
    std::map<std::size_t, std::string> exact;
    std::string line;
    int number = 0;
    while (std::getline(in, line)) {
        ++number;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line.empty() || line[0] == '"') continue;
        if (line[0] == '#') {
            read_comment(line, log, exact);
            continue;
        }
        try {
            hlog_entry e;
            std::string rest = line;
            if (rest.rfind("Tag=", 0) == 0) {
                const std::size_t comma = rest.find(',');
                if (comma == std::string::npos) throw std::runtime_error("a tag without a comma");
                e.tag = rest.substr(4, comma - 4);
                rest = rest.substr(comma + 1);
            }
            std::istringstream fields(rest);
            std::string start, length, max, encoded;
            if (!std::getline(fields, start, ',') || !std::getline(fields, length, ',') ||
                !std::getline(fields, max, ',') || !std::getline(fields, encoded) || encoded.empty())
                throw std::runtime_error("not StartTimestamp,Interval_Length,Interval_Max,histogram");
            e.start_s = std::stod(start);
            e.length_s = std::stod(length);
            e.h = packed_histogram::pack(hdr_decode_compressed_base64(encoded));  // checked here, to name the line
            e.h.encoded = encoded;
            log.entries.push_back(std::move(e));
        } catch (const std::exception& e) {
            throw std::runtime_error("line " + std::to_string(number) + ": " + e.what());
        }
    }
    for (const auto& [i, value] : exact) {
        unsigned long long min = 0, max = 0, sum = 0;
        if (i >= log.entries.size() || std::sscanf(value.c_str(), "min %llu max %llu sum %llu", &min, &max, &sum) != 3)
            throw std::runtime_error("a bad '#[fflight exact " + std::to_string(i) + ": ...]' line");
        packed_histogram& h = log.entries[i].h;
        if (h.count) h.min = min, h.max = max, h.sum = sum;
    }
    return log;
}

}  // namespace fflight::client
