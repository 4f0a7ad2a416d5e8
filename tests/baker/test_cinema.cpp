// tests/baker/test_cinema.cpp: the Cinema Spec D export (ibvr/baker/cinema.h): the angles against
// cameras placed by hand, floats with a decimal point, a baked asset's database (one row per key
// view, FILE last and present, the images equal to the key views), replacement of an older
// database, and refusals that leave nothing behind.
#include "bake_test_util.h"
#include "test_util.h"

#include <ibvr/baker/bake.h>
#include <ibvr/baker/cinema.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/rayslices.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

using namespace ibvr;
namespace fs = std::filesystem;

namespace {

formats::Camera cameraFrom(double x, double y, double z) {
    formats::Camera c;
    c.eye[0] = 1 + x, c.eye[1] = 2 + y, c.eye[2] = 3 + z;
    c.at[0] = 1, c.at[1] = 2, c.at[2] = 3;
    c.up[0] = 0, c.up[1] = 0, c.up[2] = 1;
    return c;
}

std::vector<std::vector<std::string>> parseCsv(const std::string& text) {
    std::vector<std::vector<std::string>> rows;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
        EXPECT_FALSE(line.empty());
        EXPECT_EQ(line.back(), '\r') << "RFC 4180 lines end in CRLF";
        if (!line.empty() && line.back() == '\r') line.pop_back();
        std::vector<std::string> fields;
        std::string f;
        std::istringstream ls(line);
        while (std::getline(ls, f, ',')) fields.push_back(f);
        rows.push_back(fields);
    }
    return rows;
}

std::string bakeSmall(const std::string& dir) {
    baker::BakeParams p = test::smallBake(test::writeBallVolume(dir));
    const std::string asset = dir + "/a.olf";
    EXPECT_TRUE(baker::bakeAsset(asset, p, nullptr).ok());
    return asset;
}

}  // namespace

TEST(Cinema, AnglesFollowParaViewsSphericalCamera) {
    double phi, theta;
    baker::cinemaAngles(cameraFrom(5, 0, 0), &phi, &theta);  // on +x
    EXPECT_NEAR(phi, 0, 1e-12);
    EXPECT_NEAR(theta, 0, 1e-12);
    baker::cinemaAngles(cameraFrom(0, -5, 0), &phi, &theta);  // clockwise from +x seen from +z
    EXPECT_NEAR(phi, 90, 1e-12);
    baker::cinemaAngles(cameraFrom(0, 5, 0), &phi, &theta);
    EXPECT_NEAR(phi, 270, 1e-12);
    baker::cinemaAngles(cameraFrom(-5, 0, 5), &phi, &theta);
    EXPECT_NEAR(phi, 180, 1e-12);
    EXPECT_NEAR(theta, 45, 1e-12);
    baker::cinemaAngles(cameraFrom(0, 0, -2), &phi, &theta);  // below: the pole
    EXPECT_NEAR(theta, -90, 1e-12);
    EXPECT_EQ(phi, 0);
}

TEST(Cinema, FloatsAlwaysHaveADecimalPoint) {
    EXPECT_EQ(baker::cinemaFloat(30), "30.0");
    EXPECT_EQ(baker::cinemaFloat(0.5), "0.5");
    EXPECT_EQ(baker::cinemaFloat(-0.0), "-0.0");
    EXPECT_EQ(baker::cinemaFloat(1e21), "1.0e+21");
    EXPECT_EQ(baker::cinemaFloat(0.1), "0.1");  // shortest digits that read back exactly
    EXPECT_EQ(std::stod(baker::cinemaFloat(1.0 / 3.0)), 1.0 / 3.0);
}

TEST(Cinema, DatabaseHoldsEveryKeyViewWithItsCamera) {
    const std::string dir = test::makeTempDir("cinema_db");
    const std::string asset = bakeSmall(dir), out = dir + "/views.cdb";
    baker::CinemaReport report;
    formats::Status s = baker::writeCinemaDatabase(asset, out, {}, &report);
    ASSERT_TRUE(s.ok()) << s.message;
    formats::AssetReader reader;
    ASSERT_TRUE(reader.openFile(asset).ok());
    EXPECT_EQ(report.views, reader.keyViewCount());
    const auto rows = parseCsv(test::readFileBytes(out + "/data.csv"));
    ASSERT_EQ(rows.size(), size_t(reader.keyViewCount()) + 1);
    const std::vector<std::string> header = {"phi",   "theta", "key_view", "eye_x",        "eye_y",
                                             "eye_z", "at_x",  "at_y",     "at_z",         "up_x",
                                             "up_y",  "up_z",  "fov",      "ortho_height", "FILE"};
    EXPECT_EQ(rows[0], header);
    for (size_t v = 0; v < reader.keyViewCount(); ++v) {
        const auto& row = rows[v + 1];
        ASSERT_EQ(row.size(), header.size());
        for (size_t c = 0; c + 1 < row.size(); ++c) {
            if (c != 2) {
                EXPECT_NE(row[c].find('.'), std::string::npos) << "float without a decimal point: " << row[c];
            }
        }
        EXPECT_EQ(row[2], std::to_string(v));
        const formats::Camera& cam = reader.cameras()[v];
        double phi, theta;
        baker::cinemaAngles(cam, &phi, &theta);
        EXPECT_EQ(std::stod(row[0]), phi);
        EXPECT_EQ(std::stod(row[1]), theta);
        EXPECT_EQ(std::stod(row[3]), cam.eye[0]);
        EXPECT_EQ(std::stod(row[12]), cam.fov_deg);
        // The image: the key view at full size, straight alpha (the premultiplied bytes read back).
        formats::ImageRGBA img;
        ASSERT_TRUE(formats::readPngRGBA(out + "/" + row.back(), &img).ok()) << row.back();
        formats::KeyViewImage kv;
        ASSERT_TRUE(reader.decodeKeyView(uint32_t(v), &kv).ok());
        ASSERT_EQ(img.width, kv.width);
        ASSERT_EQ(img.height, kv.height);
        double worst = 0, alpha = 0;
        for (uint32_t y = 0; y < kv.crop_h; ++y)
            for (uint32_t x = 0; x < kv.crop_w; ++x)
                for (size_t c = 0; c < 4; ++c) {
                    const double want = kv.rgba[(size_t(y) * kv.crop_w + x) * 4 + c] / 255.0;
                    const double got = img.rgba[((size_t(y) + kv.crop_y) * img.width + x + kv.crop_x) * 4 + c];
                    worst = std::max(worst, std::fabs(got - want));
                    if (c == 3) alpha += got;
                }
        EXPECT_LT(worst, 1.01 / 255.0) << "view " << v;
        EXPECT_GT(alpha, 3.0) << "view " << v;
    }
}

TEST(Cinema, ReplacesAnOlderDatabaseAndRefusesAnythingElse) {
    const std::string dir = test::makeTempDir("cinema_replace");
    const std::string asset = bakeSmall(dir), out = dir + "/views.cdb";
    fs::create_directories(out + "/image");
    test::writeFileBytes(out + "/data.csv", "old\r\n");
    test::writeFileBytes(out + "/image/stale.png", "x");
    ASSERT_TRUE(baker::writeCinemaDatabase(asset, out, {}, nullptr).ok());
    EXPECT_NE(test::readFileBytes(out + "/data.csv"), "old\r\n");
    EXPECT_FALSE(fs::exists(out + "/image/stale.png"));
    // Something that is not a Cinema database is never replaced.
    const std::string other = dir + "/mine";
    fs::create_directories(other);
    test::writeFileBytes(other + "/notes.txt", "keep me");
    formats::Status s = baker::writeCinemaDatabase(asset, other, {}, nullptr);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("not a Cinema database"), std::string::npos) << s.message;
    EXPECT_EQ(test::readFileBytes(other + "/notes.txt"), "keep me");
    // A damaged asset: an error naming it, and no database nor temporary left.
    std::string bytes = test::readFileBytes(asset);
    bytes[bytes.size() - 40] = char(bytes[bytes.size() - 40] ^ 0x55);
    test::writeFileBytes(dir + "/bad.olf", bytes);
    s = baker::writeCinemaDatabase(dir + "/bad.olf", dir + "/bad.cdb", {}, nullptr);
    EXPECT_FALSE(s.ok());
    EXPECT_FALSE(fs::exists(dir + "/bad.cdb"));
    for (const auto& e : fs::directory_iterator(dir))
        EXPECT_EQ(e.path().filename().string().find(".partial-"), std::string::npos) << e.path();
}
