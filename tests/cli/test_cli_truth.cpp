// tests/cli/test_cli_truth.cpp: `ibvr-bake truth` and `ibvr-bake slices` as the contract
// (docs/cli.md) describes them: outputs, view sets, ray-slice sets that read back,
// determinism across --threads, and one-line errors with nothing written.
#include <ibvr/baker/nrrd_write.h>
#include <ibvr/baker/raycast.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/rayslices.h>

#include "cli_test_util.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using namespace ibvr;

using Result = test::BakeResult;
using test::bake;

// A 32^3 uint8 blob volume, box [-1, 1]^3, written as NRRD, plus a peers' text TF.
using test::Inputs;
using test::makeInputs;

const char* kCamera = "--eye 0,-5,2 --at 0,0,0 --up 0,0,1 --fov 30 --size 40x32";

TEST(CliTruth, OneCameraWritesAPng) {
    const Inputs in = makeInputs("truth_png");
    const Result r =
        bake("truth " + in.volume + " --tf " + in.tf + " " + kCamera + " -o " + in.dir + "/out.png", in.dir);
    ASSERT_EQ(r.code, 0) << r.err;
    formats::ImageRGBA img;
    ASSERT_TRUE(formats::readPngRGBA(in.dir + "/out.png", &img).ok());
    EXPECT_EQ(img.width, 40u);
    EXPECT_EQ(img.height, 32u);
    double alpha = 0;
    for (size_t i = 3; i < img.rgba.size(); i += 4) alpha += img.rgba[i];
    EXPECT_GT(alpha, 10.0);
    EXPECT_EQ(img.rgba[3], 0.0f);  // the corner misses the volume
    // The closing summary on stderr.
    EXPECT_NE(r.err.find("1 view, 1280 rays"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("samples/s"), std::string::npos) << r.err;
}

TEST(CliTruth, SameBytesForAnyThreadCount) {
    const Inputs in = makeInputs("truth_threads");
    for (const char* t : {"1", "2", "3"}) {
        const Result r = bake("truth " + in.volume + " --tf " + in.tf + " " + kCamera + " --threads " + t + " -o " +
                                  in.dir + "/t" + t + ".png",
                              in.dir);
        ASSERT_EQ(r.code, 0) << r.err;
    }
    const std::string a = test::readFileBytes(in.dir + "/t1.png");
    EXPECT_FALSE(a.empty());
    EXPECT_EQ(a, test::readFileBytes(in.dir + "/t2.png"));
    EXPECT_EQ(a, test::readFileBytes(in.dir + "/t3.png"));
}

TEST(CliTruth, ViewSetWritesADirectory) {
    const Inputs in = makeInputs("truth_views");
    const std::string out = in.dir + "/views";
    const Result r =
        bake("truth " + in.volume + " --tf " + in.tf + " --views rings:1:90 --size 24x24 -o " + out, in.dir);
    ASSERT_EQ(r.code, 0) << r.err;
    for (const char* f : {"view_0000.png", "view_0001.png", "view_0002.png", "view_0003.png", "views.json"})
        EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
    std::vector<formats::Camera> cams;
    ASSERT_TRUE(formats::camerasFromJson(test::readFileBytes(out + "/views.json"), "views.json", &cams).ok());
    EXPECT_EQ(cams.size(), 4u);
}

TEST(CliTruth, OverAndFloatFormats) {
    const Inputs in = makeInputs("truth_formats");
    Result r =
        bake("truth " + in.volume + " --tf " + in.tf + " " + kCamera + " --over 1,1,1 -o " + in.dir + "/w.png", in.dir);
    ASSERT_EQ(r.code, 0) << r.err;
    formats::ImageRGBA img;
    ASSERT_TRUE(formats::readPngRGBA(in.dir + "/w.png", &img).ok());
    EXPECT_FLOAT_EQ(img.rgba[0], 1.0f);  // background white, opaque RGB
    EXPECT_FLOAT_EQ(img.rgba[3], 1.0f);
    r = bake("truth " + in.volume + " --tf " + in.tf + " " + kCamera + " --format float -o " + in.dir + "/f.npy",
             in.dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string npy = test::readFileBytes(in.dir + "/f.npy");
    ASSERT_GT(npy.size(), 128u);
    EXPECT_EQ(npy.substr(1, 5), "NUMPY");
    EXPECT_NE(npy.find("'shape': (32, 40, 4)"), std::string::npos);
    EXPECT_EQ((npy.size() - 128) % (32 * 40 * 4 * 4), 0u);
}

TEST(CliTruth, ShadeTakesTheHeadlightTerms) {
    const Inputs in = makeInputs("truth_shade");
    auto run = [&](const std::string& flags, const std::string& name) {
        const Result r = bake("truth " + in.volume + " --tf " + in.tf + " " + kCamera + " " + flags +
                                  " --format float -o " + in.dir + "/" + name,
                              in.dir);
        EXPECT_EQ(r.code, 0) << r.err;
        return test::readFileBytes(in.dir + "/" + name);
    };
    const std::string plain = run("", "plain.npy"), lit = run("--shade", "lit.npy");
    // The defaults are vtkVolumeProperty's: spelled out, the same bytes; another term, others.
    const std::string spelled =
        run("--shade --ambient 0.1 --diffuse 0.7 --specular 0.2 --specular-power 10", "spelled.npy");
    const std::string dull = run("--shade --specular 0", "dull.npy");
    ASSERT_FALSE(plain.empty());
    EXPECT_NE(plain, lit);
    EXPECT_EQ(lit, spelled);
    EXPECT_NE(lit, dull);
}

// bake --supersample 2: the asset's key views keep --size, and the asset says how they were made.
TEST(CliBake, SupersampleKeepsTheKeyViewSize) {
    const Inputs in = makeInputs("bake_supersample");
    const std::string asset = in.dir + "/ss.olf";
    Result r = bake("bake " + in.volume + " --tf " + in.tf +
                        " --views sphere:3 --size 24x16 --slices 4 --supersample 2 -o " + asset,
                    in.dir);
    ASSERT_EQ(r.code, 0) << r.err;
    formats::AssetReader reader;
    ASSERT_TRUE(reader.openFile(asset).ok());
    ASSERT_EQ(reader.keyViewCount(), 3u);
    for (uint32_t v = 0; v < reader.keyViewCount(); ++v) {
        formats::KeyViewImage k;
        ASSERT_TRUE(reader.decodeKeyView(v, &k).ok());
        EXPECT_EQ(k.width, 24u);
        EXPECT_EQ(k.height, 16u);
    }
    const std::string meta(reader.metadataJson());
    EXPECT_TRUE(meta.find("\"supersample\":2") != std::string::npos ||
                meta.find("\"supersample\": 2") != std::string::npos)
        << meta;
    // Out of range: refused before any work.
    r = bake("bake " + in.volume + " --tf " + in.tf + " --views sphere:3 --size 24x16 --supersample 5 -o " + in.dir +
                 "/x.olf",
             in.dir);
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find("--supersample"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(in.dir + "/x.olf"));
}

// bake --quantize auto: with a supersampled bake it records "auto" and says per step how many key
// views took it; without one (or with pack, which has no finer render) it is refused by its flag.
TEST(CliBake, QuantizeAutoSaysWhatItChose) {
    const Inputs in = makeInputs("bake_quantize_auto");
    const std::string asset = in.dir + "/auto.olf";
    Result r = bake(
        "bake " + in.volume + " --tf " + in.tf +
            " --views sphere:3 --size 24x16 --slices 4 --supersample 2 --downsample fit --quantize auto -o " + asset,
        in.dir);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.err.find("--quantize auto: key views 3 at step "), std::string::npos) << r.err;
    formats::AssetReader reader;
    ASSERT_TRUE(reader.openFile(asset).ok());
    const std::string meta(reader.metadataJson());
    EXPECT_TRUE(meta.find("\"colour_step\":\"auto\"") != std::string::npos ||
                meta.find("\"colour_step\": \"auto\"") != std::string::npos)
        << meta;
    r = bake("bake " + in.volume + " --tf " + in.tf + " --views sphere:3 --size 24x16 --quantize auto -o " + in.dir +
                 "/x.olf",
             in.dir);
    EXPECT_EQ(r.code, 1);
    EXPECT_EQ(r.err.rfind("ibvr-bake: --quantize: auto needs supersample 2 or more", 0), 0u) << r.err;
    EXPECT_FALSE(fs::exists(in.dir + "/x.olf"));
    r = bake("pack " + in.dir + " --proxy " + in.dir + "/none.ply --quantize auto -o " + in.dir + "/x.olf", in.dir);
    EXPECT_EQ(r.code, 1);
    EXPECT_EQ(r.err.rfind("ibvr-bake: --quantize: auto only with bake --supersample", 0), 0u) << r.err;
    EXPECT_FALSE(fs::exists(in.dir + "/x.olf"));
    for (const char* q : {"65", "0"}) {
        r = bake("bake " + in.volume + " --tf " + in.tf + " --views sphere:3 --size 24x16 --supersample 2 --quantize " +
                     q + " -o " + in.dir + "/x.olf",
                 in.dir);
        EXPECT_NE(r.code, 0) << q;
        EXPECT_NE(r.err.find("--quantize"), std::string::npos) << r.err;
        EXPECT_FALSE(fs::exists(in.dir + "/x.olf"));
    }
}

// bake --depth-from-views: says how many texels took a new depth; with --shard each part says that
// merge refines the depth planes, and merge says how many texels it moved: as many as the one
// process did, for the same bytes. An editable asset's recut refines its views again, for the bytes of
// the bake with the same planes. With --no-depth it is refused by its flag, and nothing is written.
TEST(CliBake, DepthFromViewsSaysWhatItMovedAlsoWhenMerged) {
    const Inputs in = makeInputs("bake_depth_from_views");
    const std::string base = "bake " + in.volume + " --tf " + in.tf + " --views rings:2:10 --size 24x16 --slices 4";
    Result r = bake(base + " --depth-from-views -o " + in.dir + "/a.olf", in.dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto moved = [](const std::string& err) {
        const std::string key = "--depth-from-views: ";
        const size_t at = err.find(key);
        if (at == std::string::npos || err.find(" texels took a new depth", at) == std::string::npos) return -1LL;
        return std::atoll(err.c_str() + at + key.size());
    };
    const long long one = moved(r.err);
    EXPECT_GT(one, 0) << r.err;
    for (int k = 0; k < 2; ++k) {
        r = bake(base + " --depth-from-views --shard " + std::to_string(k) + "/2 -o " + in.dir + "/p" +
                     std::to_string(k) + ".part",
                 in.dir);
        ASSERT_EQ(r.code, 0) << r.err;
        EXPECT_NE(r.err.find("--depth-from-views: merge refines the depth planes"), std::string::npos) << r.err;
    }
    r = bake("merge " + in.dir + "/p1.part " + in.dir + "/p0.part -o " + in.dir + "/m.olf", in.dir);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(moved(r.err), one) << r.err;
    EXPECT_TRUE(test::readFileBytes(in.dir + "/m.olf") == test::readFileBytes(in.dir + "/a.olf"));
    // Editable: recut refines the recomposed views as the bake does, for the bake's bytes.
    const std::string clip = " --clip=0,1,0,0.2";
    r = bake(base + " --depth-from-views --editable -o " + in.dir + "/e.olf", in.dir);
    ASSERT_EQ(r.code, 0) << r.err;
    r = bake(base + " --depth-from-views --editable" + clip + " -o " + in.dir + "/e_clip.olf", in.dir);
    ASSERT_EQ(r.code, 0) << r.err;
    r = bake("recut " + in.dir + "/e.olf" + clip + " -o " + in.dir + "/recut.olf", in.dir);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.err.find("texels took a new depth"), std::string::npos) << r.err;
    EXPECT_TRUE(test::readFileBytes(in.dir + "/recut.olf") == test::readFileBytes(in.dir + "/e_clip.olf"))
        << "recut --clip P of a --depth-from-views --editable bake differs from that bake with --clip P";
    r = bake(base + " --depth-from-views --no-depth -o " + in.dir + "/n.olf", in.dir);
    EXPECT_EQ(r.code, 1);
    EXPECT_EQ(r.err.rfind("ibvr-bake: --depth-from-views: needs", 0), 0u) << r.err;
    EXPECT_FALSE(fs::exists(in.dir + "/n.olf"));
}

// bake --fit-around: needs --downsample fit; refused by its flag otherwise (and with --clip), with
// nothing written. (Its bytes under --shard and mpirun: tests/cli/test_cli_shard.cpp, test_cli_mpi.cpp.)
TEST(CliBake, FitAroundIsRefusedByItsFlagWithoutTheFit) {
    const Inputs in = makeInputs("bake_fit_around_flag");
    const std::string base = "bake " + in.volume + " --tf " + in.tf + " --views rings:2:10 --size 24x16 --slices 4";
    for (const std::string extra : {"", " --supersample 2 --downsample fit --clip=0,1,0,0.2"}) {
        const Result r = bake(base + extra + " --fit-around -o " + in.dir + "/a.olf", in.dir);
        EXPECT_EQ(r.code, 1) << extra;
        EXPECT_EQ(r.err.rfind("ibvr-bake: --fit-around: needs", 0), 0u) << r.err;
        EXPECT_FALSE(fs::exists(in.dir + "/a.olf"));
    }
}

// bake --fit-centres: needs --downsample fit; refused by its flag otherwise, with nothing written.
TEST(CliBake, FitCentresIsRefusedByItsFlagWithoutTheFit) {
    const Inputs in = makeInputs("bake_fit_centres_flag");
    const std::string base = "bake " + in.volume + " --tf " + in.tf + " --views rings:2:10 --size 24x16 --slices 4";
    for (const std::string extra : {"", " --supersample 2"}) {
        const Result r = bake(base + extra + " --fit-centres -o " + in.dir + "/a.olf", in.dir);
        EXPECT_EQ(r.code, 1) << extra;
        EXPECT_EQ(r.err.rfind("ibvr-bake: --fit-centres: needs", 0), 0u) << r.err;
        EXPECT_FALSE(fs::exists(in.dir + "/a.olf"));
    }
}

// bake --fitted: the bytes of the five options it stands for; an option of those given as well
// keeps its value (--quantize 2, --downsample box), --no-depth leaves the depth pass off, and
// --editable is refused by the flag, with nothing written.
TEST(CliBake, FittedIsTheFittedBakeInOneFlag) {
    const Inputs in = makeInputs("bake_fitted");
    const std::string base = "bake " + in.volume + " --tf " + in.tf + " --views rings:1:30 --size 24x16 --slices 4";
    const std::string spelled = " --supersample 2 --downsample fit --quantize auto --depth-from-views --fit-centres";
    const auto same = [&](const std::string& fitted, const std::string& spelt, const char* what) {
        Result r = bake(base + fitted + " -o " + in.dir + "/a.olf", in.dir);
        ASSERT_EQ(r.code, 0) << r.err;
        r = bake(base + spelt + " -o " + in.dir + "/b.olf", in.dir);
        ASSERT_EQ(r.code, 0) << r.err;
        EXPECT_TRUE(test::readFileBytes(in.dir + "/a.olf") == test::readFileBytes(in.dir + "/b.olf")) << what;
    };
    same(" --fitted", spelled, "--fitted");
    ASSERT_EQ(bake(base + " -o " + in.dir + "/default.olf", in.dir).code, 0);
    EXPECT_FALSE(test::readFileBytes(in.dir + "/a.olf") == test::readFileBytes(in.dir + "/default.olf"))
        << "--fitted is not the default bake";
    same(" --fitted --quantize 2", " --supersample 2 --downsample fit --quantize 2 --depth-from-views --fit-centres",
         "--fitted --quantize 2");
    same(" --fitted --downsample box", " --supersample 2 --quantize auto --depth-from-views", "--downsample box");
    same(" --fitted --no-depth", " --supersample 2 --downsample fit --quantize auto --fit-centres --no-depth",
         "--no-depth");
    const Result r = bake(base + " --fitted --editable -o " + in.dir + "/e.olf", in.dir);
    EXPECT_EQ(r.code, 1);
    EXPECT_EQ(r.err.rfind("ibvr-bake: --fitted: not with --editable", 0), 0u) << r.err;
    EXPECT_FALSE(fs::exists(in.dir + "/e.olf"));
}

TEST(CliTruth, BadInputIsOneLineAndWritesNothing) {
    const Inputs in = makeInputs("truth_errors");
    const std::string out = in.dir + "/never.png";
    const std::vector<std::string> bad = {
        "truth " + in.dir + "/missing.nrrd --tf " + in.tf + " " + kCamera + " -o " + out,
        "truth " + in.volume + " --tf " + in.dir + "/missing.json " + kCamera + " -o " + out,
        "truth " + in.volume + " --tf " + in.tf + " --eye 0,0,0 --at 0,0,0 --up 0,0,1 -o " + out,
        "truth " + in.volume + " --tf " + in.tf + " " + kCamera + " --format jpeg -o " + out,
        "truth " + in.volume + " --tf " + in.tf + " " + kCamera + " --clip 0,0,0,1 -o " + out,
        "truth " + in.volume + " --tf " + in.tf + " " + kCamera + " -o " + in.dir + "/no/such/dir/x.png",
        "slices " + in.volume + " --tf " + in.tf + " " + kCamera + " --slices 3 --slice-depths 4,5 -o " + in.dir + "/s",
        "slices " + in.volume + " --tf " + in.tf + " " + kCamera + " --slice-depths 5,4 -o " + in.dir + "/s",
        "truth " + in.volume + " --tf " + in.tf + " " + kCamera + " --ambient 0.2 -o " + out,
        "truth " + in.volume + " --tf " + in.tf + " " + kCamera + " --shade --specular -1 -o " + out,
        "bake " + in.volume + " --tf " + in.tf + " --views sphere:2 --size 16x16 --specular-power 5 -o " + out,
        "bake " + in.volume + " --tf " + in.tf + " --views sphere:2 --size 16x16 --supersample 2 --editable -o " + out,
    };
    for (const std::string& args : bad) {
        const Result r = bake(args, in.dir);
        EXPECT_EQ(r.code, 1) << args;
        EXPECT_EQ(r.err.rfind("ibvr-bake: ", 0), 0u) << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    }
    EXPECT_FALSE(fs::exists(out));
    EXPECT_FALSE(fs::exists(in.dir + "/s/views.json"));
}

TEST(CliSlices, WritesARaySliceSetThatReadsBack) {
    const Inputs in = makeInputs("slices_set");
    const std::string out = in.dir + "/set";
    const Result r = bake("slices " + in.volume + " --tf " + in.tf + " " + kCamera + " --slices 4 -o " + out, in.dir);
    ASSERT_EQ(r.code, 0) << r.err;
    formats::RaySliceSet set;
    formats::Status s = formats::readRaySliceSet(out, &set);
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_EQ(set.views.size(), 1u);
    ASSERT_EQ(set.views[0].slices.size(), 4u);
    // Default depths: d_k = dmin + k (dmax - dmin)/4 over the box [-1,1]^3 seen from (0,-5,2).
    double dmin = 1e9, dmax = -1e9;
    const double n[3] = {0, 5 / std::sqrt(29.0), -2 / std::sqrt(29.0)};
    for (int c = 0; c < 8; ++c) {
        const double p[3] = {c & 1 ? 1.0 : -1.0, (c & 2 ? 1.0 : -1.0) + 5, (c & 4 ? 1.0 : -1.0) - 2};
        const double d = p[0] * n[0] + p[1] * n[1] + p[2] * n[2];
        dmin = std::min(dmin, d);
        dmax = std::max(dmax, d);
    }
    double last_alpha = 1e30;
    for (size_t k = 0; k < 4; ++k) {
        EXPECT_NEAR(set.views[0].slices[k].depth, dmin + double(k) * (dmax - dmin) / 4, 1e-9);
        formats::ImageRGBA img;
        ASSERT_TRUE(formats::readSliceImage(out, set, 0, k, &img).ok());
        double alpha = 0;
        for (size_t i = 3; i < img.rgba.size(); i += 4) alpha += img.rgba[i];
        EXPECT_LE(alpha, last_alpha + 0.5);  // slices empty out with depth (up to 16-bit rounding)
        last_alpha = alpha;
    }
    EXPECT_NE(r.err.find("4 slices + 4 front slices"), std::string::npos) << r.err;
    // Front slices (RAYSLICES.md 2.1): nothing in front of plane 0 (it touches the box), and
    // front k over slice k is slice 0, the full render, up to 16-bit rounding and the partial step
    // both count at the plane.
    formats::ImageRGBA full;
    ASSERT_TRUE(formats::readSliceImage(out, set, 0, 0, &full).ok());
    for (size_t k = 0; k < 4; ++k) {
        ASSERT_FALSE(set.views[0].slices[k].front.empty());
        formats::ImageRGBA back, front;
        ASSERT_TRUE(formats::readSliceImage(out, set, 0, k, &back).ok());
        ASSERT_TRUE(formats::readSliceImage(out, set, 0, 4 + k, &front).ok());
        double worst = 0, alpha = 0;
        for (size_t i = 0; i < full.rgba.size(); i += 4) {
            alpha += front.rgba[i + 3];
            for (int c = 0; c < 4; ++c)
                worst = std::max(worst, double(std::abs(front.rgba[i + size_t(c)] +
                                                        (1.0f - front.rgba[i + 3]) * back.rgba[i + size_t(c)] -
                                                        full.rgba[i + size_t(c)])));
        }
        EXPECT_LT(worst, 0.05) << "front " << k;
        if (k == 0) {
            EXPECT_EQ(alpha, 0.0);
        } else if (k == 3) {
            EXPECT_GT(alpha, 1.0);
        }
    }
    const std::string lean = in.dir + "/lean";
    const Result r2 = bake(
        "slices " + in.volume + " --tf " + in.tf + " " + kCamera + " --slices 4 --no-front-slices -o " + lean, in.dir);
    ASSERT_EQ(r2.code, 0) << r2.err;
    formats::RaySliceSet lean_set;
    ASSERT_TRUE(formats::readRaySliceSet(lean, &lean_set).ok());
    EXPECT_TRUE(lean_set.views[0].slices[0].front.empty());
    EXPECT_FALSE(std::filesystem::exists(lean + "/view_0000/front_000.png"));
}

TEST(CliSlices, ExplicitDepthsAndViewSets) {
    const Inputs in = makeInputs("slices_views");
    const std::string out = in.dir + "/set";
    const Result r = bake("slices " + in.volume + " --tf " + in.tf +
                              " --views sphere:3 --size 16x16 --slice-depths 1,2.5,4 --bits 8 -o " + out,
                          in.dir);
    ASSERT_EQ(r.code, 0) << r.err;
    formats::RaySliceSet set;
    ASSERT_TRUE(formats::readRaySliceSet(out, &set).ok());
    ASSERT_EQ(set.views.size(), 3u);
    for (const auto& v : set.views) {
        ASSERT_EQ(v.slices.size(), 3u);
        EXPECT_DOUBLE_EQ(v.slices[1].depth, 2.5);
    }
}

}  // namespace
