// HdrHistogram's histogram encoding and interval log (.hlog), which
// fflight bench --hdr-out writes and fflight report reads; HdrHistogram's
// own tools (Java's HistogramLogReader and HistogramLogProcessor,
// HdrHistogram_c's hdr_log_read, hdr-histogram-js) read it too.
//
// A histogram is HdrHistogram's V2 encoding (HdrHistogram_c's
// hdr_encode_compressed, byte for byte): a 40-byte big-endian header (cookie
// 0x1c849303 | 0x10, payload length, normalizing index offset 0, significant
// digits 2, lowest discernible value 1, highest trackable value, conversion
// ratio 1.0), then the counts up to the max's bucket as ZigZag LEB128 (a run
// of empty buckets as its negated length); that deflated by zlib behind an
// 8-byte header (cookie 0x1c849304 | 0x10, length), and in the log base64.
// fflight's histogram has HdrHistogram's bucket layout, so its counts are
// written as they are. Values are nanoseconds; the log's Interval_Max is in
// milliseconds (the max over HdrHistogram's "max value unit ratio" 1e6), with
// six decimals, so it is exact.
#pragma once

#include <cstdint>
#include <istream>
#include <map>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "histogram.hpp"

namespace fflight::client {

// The V2 encoding, uncompressed (cookie 0x1c849313).
std::vector<std::uint8_t> hdr_encode(const histogram& h);
// The V2 compressed encoding (cookie 0x1c849314), as base64.
std::string hdr_encode_compressed_base64(const histogram& h);
// The reverse, of any encoding at 2 significant digits with lowest discernible value 1 (what
// fflight writes); throws std::runtime_error saying what is wrong. The min, max and sum are the
// buckets' (the encoding has no others): hlog_entry's exact ones replace them.
histogram hdr_decode_compressed_base64(std::string_view text);

std::string base64_encode(const std::vector<std::uint8_t>& bytes);
std::vector<std::uint8_t> base64_decode(std::string_view text);  // throws std::runtime_error

// A histogram kept small (a time series has one an interval): its compressed encoding, as
// base64, and its exact count, min, max and sum.
struct packed_histogram {
    std::string encoded;
    std::uint64_t count = 0, min = 0, max = 0, sum = 0;

    static packed_histogram pack(const histogram& h);
    histogram unpack() const;
};

// One line of the log: a tagged histogram over an interval.
struct hlog_entry {
    std::string tag;      // "corrected", "uncorrected", "send_lateness"
    double start_s = 0;   // after the log's base time
    double length_s = 0;  // the interval's length
    packed_histogram h;   // nanoseconds
};

struct hlog {
    double start_time = 0;  // seconds since the epoch (StartTime and BaseTime)
    // fflight's own header lines, "#[fflight KEY: VALUE]", which HdrHistogram's readers skip: the
    // run's figures for fflight report (and each histogram's exact min, max and sum).
    std::map<std::string, std::string> fields;
    std::vector<hlog_entry> entries;
};

void write_hlog(std::ostream& out, const hlog& log);
// Throws std::runtime_error naming the line that is wrong (the caller adds the file's name).
hlog read_hlog(std::istream& in);

}  // namespace fflight::client
