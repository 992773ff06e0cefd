// A fuzz target as a Catch2 test: every checked-in input of its corpus
// (tests/fuzz/corpus/<target>/) and every input that once crashed it
// (tests/fuzz/crashes/<target>/) is run through the target again, then a few
// thousand deterministic mutations of them, so the ordinary (gcc) build and
// the sanitizer builds keep every fuzzing finding as a regression test. A
// broken invariant aborts with its message, which Catch2 reports as a fatal
// signal inside the test case named after the target.
#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

namespace fs = std::filesystem;

std::vector<std::uint8_t> read_file(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

std::vector<fs::path> inputs(const fs::path& dir) {
    std::vector<fs::path> out;
    if (!fs::is_directory(dir)) return out;
    for (const auto& e : fs::directory_iterator(dir)) {
        if (e.is_regular_file() && e.path().filename().string()[0] != '.') out.push_back(e.path());
    }
    std::sort(out.begin(), out.end());
    return out;
}

int run(const std::vector<std::uint8_t>& bytes) {
    // A copy of exactly the input's size, so ASan sees reads past its end.
    auto* copy = new std::uint8_t[std::max<std::size_t>(bytes.size(), 1)];
    std::copy(bytes.begin(), bytes.end(), copy);
    const int r = LLVMFuzzerTestOneInput(copy, bytes.size());
    delete[] copy;
    return r;
}

fs::path source_dir() {
    const char* d = std::getenv("FFLIGHT_TEST_SOURCE_DIR");
    if (!d || !*d) FAIL("FFLIGHT_TEST_SOURCE_DIR is not set (ctest sets it to tests/fuzz)");
    return d;
}

}  // namespace

TEST_CASE(FFLIGHT_FUZZ_TARGET ": the seed corpus and every past crash input pass", "[fuzz]") {
    const fs::path root = source_dir();
    const auto corpus = inputs(root / "corpus" / FFLIGHT_FUZZ_TARGET);
    REQUIRE(corpus.size() >= 3);  // the corpus is checked in: missing files are a failure
    std::vector<fs::path> all = corpus;
    for (const auto& p : inputs(root / "crashes" / FFLIGHT_FUZZ_TARGET)) all.push_back(p);
    CHECK(run({}) == 0);
    for (const auto& p : all) {
        INFO("input " << p.string());
        CHECK(run(read_file(p)) == 0);
    }
}

TEST_CASE(FFLIGHT_FUZZ_TARGET ": deterministic mutations of the corpus pass", "[fuzz]") {
    const auto corpus = inputs(source_dir() / "corpus" / FFLIGHT_FUZZ_TARGET);
    REQUIRE(!corpus.empty());
    const std::uint32_t seed = 20240601;
    INFO("seed " << seed);
    std::mt19937 rng(seed);
    const std::uint8_t interesting[] = {0,   1,   0x7f, 0x80, 0xff, '"',  '\\', '{',
                                        '}', '[', ']',  ',',  ':',  '\n', '-',  'e'};
    int runs = 0;
    for (const auto& p : corpus) {
        const std::vector<std::uint8_t> original = read_file(p);
        for (int m = 0; m < 200; ++m) {
            std::vector<std::uint8_t> b = original;
            const int edits = 1 + static_cast<int>(rng() % 4);
            for (int e = 0; e < edits && !b.empty(); ++e) {
                const std::size_t at = rng() % b.size();
                switch (rng() % 5) {
                    case 0:
                        b[at] = static_cast<std::uint8_t>(rng());
                        break;
                    case 1:
                        b[at] = interesting[rng() % sizeof interesting];
                        break;
                    case 2:
                        b.resize(at);
                        break;
                    case 3:
                        b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), interesting[rng() % sizeof interesting]);
                        break;
                    default:
                        b.erase(b.begin() + static_cast<std::ptrdiff_t>(at));
                        break;
                }
            }
            INFO("mutation " << m << " of " << p.string());
            CHECK(run(b) == 0);
            ++runs;
        }
    }
    CHECK(runs == static_cast<int>(200 * corpus.size()));
}
