// tests/cli/test_cli_shard.cpp: the sharded bake through the built ibvr-bake (part.h): the parts of N
// shards, merged in any order, give exactly the bytes of the one-process bake (plain, editable with
// a clip, sphere proxy, shaded), and merge refuses parts that do not make one bake with one line naming the
// part and the field, writing nothing.
#include "cli_test_util.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <initializer_list>
#include <string>

namespace {

namespace fs = std::filesystem;
using namespace ibvr;

const char* const kArgs = " --views sphere:7 --size 24x24 --slices 4 --faces 600 --level 3";

struct Baked {
    test::Inputs in;
    std::string base;  // "ibvr-bake bake VOLUME --tf TF ARGS"
};

Baked prepare(const std::string& tag, const std::string& extra = "") {
    Baked b{test::makeInputs(tag), ""};
    b.base = test::toolPath("ibvr-bake") + " bake " + b.in.volume + " --tf " + b.in.tf + kArgs + extra;
    return b;
}

// Runs a command; on failure returns its stderr in `err`.
int run(const std::string& cmd, const std::string& dir, std::string* err = nullptr) {
    const std::string err_file = dir + "/err.txt";
    const int rc = test::run(cmd, err_file);
    if (err) *err = test::readFileBytes(err_file);
    return rc;
}

// The words joined with spaces (built up by append: GCC 12 at -O3 warns falsely on long chains of +).
std::string words(std::initializer_list<std::string> items) {
    std::string out;
    for (const std::string& w : items) {
        if (!out.empty()) out.append(" ");
        out.append(w);
    }
    return out;
}

std::string part(const Baked& b, int k, int n) {
    return b.in.dir + "/p" + std::to_string(k) + "of" + std::to_string(n);
}

void bakeParts(const Baked& b, int n, const std::string& extra = "") {
    for (int k = 0; k < n; ++k) {
        std::string err;
        ASSERT_EQ(
            run(b.base + extra + " --shard " + std::to_string(k) + "/" + std::to_string(n) + " -o " + part(b, k, n),
                b.in.dir, &err),
            0)
            << err;
    }
}

}  // namespace

TEST(CliShard, MergedPartsAreTheOneProcessBytesForEveryShardCount) {
    const Baked b = prepare("shard_plain");
    std::string err;
    ASSERT_EQ(run(b.base + " -o " + b.in.dir + "/one.olf", b.in.dir, &err), 0) << err;
    const std::string one = test::readFileBytes(b.in.dir + "/one.olf");
    ASSERT_FALSE(one.empty());
    for (int n : {1, 2, 3, 9}) {  // 9 > 7 views: two shards own none
        bakeParts(b, n);
        std::string parts;
        for (int k = n - 1; k >= 0; --k) parts.append(" ").append(part(b, (k * 5) % n, n));  // shuffled
        const std::string out = b.in.dir + "/merged" + std::to_string(n) + ".olf";
        ASSERT_EQ(run(test::toolPath("ibvr-bake") + " merge" + parts + " -o " + out, b.in.dir, &err), 0) << err;
        EXPECT_TRUE(test::readFileBytes(out) == one) << n << " shards";
    }
}

// (The default proxy is the sphere; --proxy iso keeps the wrapped isosurface's bakes covered.)
TEST(CliShard, EditableClippedAndIsoBakesMergeToTheSameBytes) {
    for (const std::string extra : {" --editable --clip=0,1,0,0.2", " --editable --depth-from-views",
                                    " --proxy iso --no-depth", " --proxy iso --editable --clip=0,1,0,0.2",
                                    " --shade --specular 0.5", " --supersample 2 --downsample fit --quantize auto",
                                    " --supersample 2 --downsample fit --quantize auto --depth-from-views --fit-around",
                                    " --supersample 2 --downsample fit --fit-centres --clip=0,1,0,0.2"}) {
        const Baked b = prepare("shard_variants", extra);
        std::string err;
        ASSERT_EQ(run(b.base + " -o " + b.in.dir + "/one.olf", b.in.dir, &err), 0) << err;
        bakeParts(b, 2);
        const std::string out = b.in.dir + "/merged.olf";
        ASSERT_EQ(run(test::toolPath("ibvr-bake") + " merge " + part(b, 1, 2) + " " + part(b, 0, 2) + " -o " + out,
                      b.in.dir, &err),
                  0)
            << err;
        EXPECT_TRUE(test::readFileBytes(out) == test::readFileBytes(b.in.dir + "/one.olf")) << extra;
    }
}

TEST(CliShard, MergeRefusesPartsThatDoNotMakeOneBake) {
    const Baked b = prepare("shard_errors");
    bakeParts(b, 3);
    bakeParts(b, 2);
    // The same bake with another slice count, as shard 1 of 3.
    std::string err;
    const std::string other = b.in.dir + "/other";
    ASSERT_EQ(run(test::toolPath("ibvr-bake") + " bake " + b.in.volume + " --tf " + b.in.tf +
                      " --views sphere:7 --size 24x24 --slices 5 --faces 600 --level 3 --shard 1/3 -o " + other,
                  b.in.dir, &err),
              0)
        << err;
    // A damaged copy (one byte of a frame flipped) and a truncated one of shard 2.
    std::string bytes = test::readFileBytes(part(b, 2, 3));
    const std::string damaged = b.in.dir + "/damaged", truncated = b.in.dir + "/truncated";
    bytes[bytes.size() / 2] = char(bytes[bytes.size() / 2] ^ 0x40);
    test::writeFileBytes(damaged, bytes);
    test::writeFileBytes(truncated, test::readFileBytes(part(b, 2, 3)).substr(0, 200));
    test::writeFileBytes(b.in.dir + "/notapart", "hello, not a part");

    const std::string p0 = part(b, 0, 3), p1 = part(b, 1, 3), p2 = part(b, 2, 3);
    struct Case {
        std::string parts, expect;
    } cases[] = {
        {words({p0, p2}), "shard 1/3 is missing"},
        {words({p0, p1, p1, p2}), p1 + ": shard: 1/3 given twice"},
        {words({p0, other, p2}), other + ": slices: differs from " + p0},
        {words({p0, p1, part(b, 1, 2)}), part(b, 1, 2) + ": shard: part of a bake in 2 shards"},
        {words({p0, p1, damaged}), damaged + ": checksum: does not match"},
        {words({p0, p1, truncated}), truncated + ": checksum: does not match"},
        {words({p0, p1, b.in.dir + "/notapart"}), b.in.dir + "/notapart: identifier: not an ibvr bake part"},
        {words({p0, p1, b.in.dir + "/absent"}), b.in.dir + "/absent"},
    };
    const std::string out = b.in.dir + "/never.olf";
    for (const Case& c : cases) {
        EXPECT_EQ(run(test::toolPath("ibvr-bake") + " merge " + c.parts + " -o " + out, b.in.dir, &err), 1) << c.parts;
        EXPECT_NE(err.find(c.expect), std::string::npos) << "expected '" << c.expect << "' in: " << err;
        EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
        EXPECT_FALSE(fs::exists(out)) << c.parts;
    }
    for (const std::string spec : {"3/3", "a/2", "1/0", "-1/2", "1", "1/2/3"}) {
        EXPECT_EQ(run(b.base + " --shard " + spec + " -o " + b.in.dir + "/x", b.in.dir, &err), 1) << spec;
        EXPECT_NE(err.find("shard: expected K/N"), std::string::npos) << err;
    }
    EXPECT_EQ(run(b.base + " --shard 0/2 --keep-slices " + b.in.dir + " -o " + b.in.dir + "/x", b.in.dir, &err), 1);
    EXPECT_NE(err.find("shard: --keep-slices and --resume are for one-process bakes"), std::string::npos) << err;
}
