// tests/formats/test_view_set.cpp: view sets (counts, order, determinism, distance fitting the
// bounding sphere, poles on z, up vectors), camera files, and the text forms of camera values.
#include <ibvr/formats/rayslices.h>
#include <ibvr/formats/view_set.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace {

using namespace ibvr::formats;
constexpr double kPi = 3.14159265358979323846;

ViewBox box() { return ViewBox{{5, -3, 1}, {15, 7, 61}}; }

void centre(const ViewBox& v, double c[3], double* r) {
    double r2 = 0;
    for (int a = 0; a < 3; ++a) {
        c[a] = 0.5 * (v.lo[a] + v.hi[a]);
        r2 += std::pow(0.5 * (v.hi[a] - v.lo[a]), 2);
    }
    *r = std::sqrt(r2);
}

// Unit direction from the centre to the eye.
void dirOf(const Camera& cam, double d[3]) {
    double n = std::sqrt(std::pow(cam.eye[0] - cam.at[0], 2) + std::pow(cam.eye[1] - cam.at[1], 2) +
                         std::pow(cam.eye[2] - cam.at[2], 2));
    for (int a = 0; a < 3; ++a) d[a] = (cam.eye[a] - cam.at[a]) / n;
}

std::vector<Camera> views(const std::string& spec, ViewSetParams p = {}) {
    std::vector<Camera> out;
    Status s = makeViewSet(spec, box(), p, &out);
    EXPECT_TRUE(s.ok()) << spec << ": " << s.message;
    return out;
}

TEST(ViewSets, RingsCountsAndLatitudes) {
    auto v = views("rings:6:4");
    ASSERT_EQ(v.size(), 540u);  // the paper's 6 rings x 90 views
    EXPECT_EQ(views("rings:7:4").size(), 630u);
    EXPECT_EQ(views("rings:1:7").size(), 51u);  // round(360/7)
    // Ring i holds views 90i..90i+89 at latitude (i - 2.5) * 4 degrees; azimuth 0 is the -y side.
    for (size_t k = 0; k < v.size(); ++k) {
        double d[3];
        dirOf(v[k], d);
        const double lat = std::asin(d[2]) * 180 / kPi;
        ASSERT_NEAR(lat, (double(k / 90) - 2.5) * 4.0, 1e-9) << k;
        const double az = std::atan2(d[0], -d[1]) * 180 / kPi;
        double want = double(k % 90) * 4.0;
        if (want > 180) want -= 360;
        ASSERT_NEAR(az, want, 1e-9) << k;
        EXPECT_EQ(v[k].up[2], 1.0);
    }
}

TEST(ViewSets, DistanceFitsTheBoundingSphere) {
    double c[3], r;
    centre(box(), c, &r);
    ViewSetParams p;
    p.fov_deg = 40;
    for (const char* spec : {"rings:3:10", "sphere:50", "hemisphere:20", "cone:20:5"}) {
        for (const Camera& cam : views(spec, p)) {
            for (int a = 0; a < 3; ++a) ASSERT_NEAR(cam.at[a], c[a], 1e-12);
            double d = std::sqrt(std::pow(cam.eye[0] - c[0], 2) + std::pow(cam.eye[1] - c[1], 2) +
                                 std::pow(cam.eye[2] - c[2], 2));
            ASSERT_NEAR(d, r / std::sin(20 * kPi / 180), 1e-9) << spec;
            EXPECT_EQ(cam.fov_deg, 40);
            EXPECT_EQ(cam.width, 256u);
        }
    }
    // A tall image: the narrower horizontal angle decides.
    p.width = 100, p.height = 200;
    const double half_h = std::atan(std::tan(20 * kPi / 180) * 0.5);
    EXPECT_NEAR(fitDistance(box(), p), r / std::sin(half_h), 1e-9);
}

TEST(ViewSets, SphereAndHemisphereAreNearUniform) {
    auto s = views("sphere:200");
    ASSERT_EQ(s.size(), 200u);
    double min_angle = 10, sum_z = 0;
    for (size_t i = 0; i < s.size(); ++i) {
        double a[3];
        dirOf(s[i], a);
        sum_z += a[2];
        for (size_t j = 0; j < i; ++j) {
            double b[3];
            dirOf(s[j], b);
            min_angle = std::min(min_angle, std::acos(std::clamp(a[0] * b[0] + a[1] * b[1] + a[2] * b[2], -1.0, 1.0)));
        }
    }
    // Fibonacci lattice: nearest neighbours ~ sqrt(4 pi / N) apart; no two views nearly coincide.
    EXPECT_GT(min_angle, 0.5 * std::sqrt(4 * kPi / 200));
    EXPECT_NEAR(sum_z, 0.0, 1e-9);
    auto h = views("hemisphere:100");
    ASSERT_EQ(h.size(), 100u);
    for (const Camera& cam : h) {
        double d[3];
        dirOf(cam, d);
        EXPECT_GT(d[2], 0.0);
    }
}

TEST(ViewSets, PolesLieOnZAndGetAFixedUp) {
    auto s = views("sphere:1");  // z = 0: the equator
    auto h = views("hemisphere:1");
    double d[3];
    dirOf(h[0], d);
    EXPECT_NEAR(d[2], 0.5, 1e-12);
    // A cone around +z holds the pole itself: its up must be +y (z is parallel to the view).
    auto c = views("cone:0:5:+z");
    ASSERT_EQ(c.size(), 1u);
    dirOf(c[0], d);
    EXPECT_NEAR(d[2], 1.0, 1e-12);
    EXPECT_EQ(c[0].up[1], 1.0);
    EXPECT_EQ(c[0].up[2], 0.0);
    auto south = views("cone:0:5:-z");
    dirOf(south[0], d);
    EXPECT_NEAR(d[2], -1.0, 1e-12);
    EXPECT_EQ(south[0].up[1], 1.0);
    (void)s;
}

TEST(ViewSets, ConeAroundFrontAxis) {
    auto c = views("cone:10:5");
    // Axis, then ring 1 (5 deg): round(360 sin 5 / 5) = 6, ring 2 (10 deg): round(360 sin 10 / 5) = 13.
    ASSERT_EQ(c.size(), 1u + 6u + 13u);
    double d[3];
    dirOf(c[0], d);
    EXPECT_NEAR(d[1], -1.0, 1e-12);
    for (size_t i = 0; i < c.size(); ++i) {
        dirOf(c[i], d);
        const double angle = std::acos(std::clamp(-d[1], -1.0, 1.0)) * 180 / kPi;
        EXPECT_NEAR(angle, i == 0 ? 0.0 : (i <= 6 ? 5.0 : 10.0), 1e-9) << i;
    }
    dirOf(c[1], d);  // rings start towards +z
    EXPECT_GT(d[2], 0.08);
    EXPECT_NEAR(d[0], 0.0, 1e-12);
    EXPECT_EQ(views("cone:10:5:+x").size(), c.size());
}

TEST(ViewSets, DeterministicOrder) {
    for (const char* spec : {"rings:6:4", "sphere:77", "hemisphere:33", "cone:30:6"}) {
        auto a = views(spec), b = views(spec);
        ASSERT_EQ(a.size(), b.size());
        for (size_t i = 0; i < a.size(); ++i)
            for (int k = 0; k < 3; ++k) {
                ASSERT_EQ(a[i].eye[k], b[i].eye[k]);
                ASSERT_EQ(a[i].up[k], b[i].up[k]);
            }
    }
}

TEST(ViewSets, CameraFile) {
    std::string dir = ibvr::test::makeTempDir("views");
    std::vector<Camera> cams = views("rings:2:60");
    cams[1].fov_deg = 12;
    cams[1].width = 64;
    std::string path = dir + "/cams.json";
    ibvr::test::writeFileBytes(path, ibvr::formats::camerasToJson(cams));
    std::vector<Camera> back;
    Status s = makeViewSet(path, box(), {}, &back);
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_EQ(back.size(), cams.size());
    for (size_t i = 0; i < cams.size(); ++i) {
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(back[i].eye[k], cams[i].eye[k], 1e-9);
        EXPECT_EQ(back[i].width, cams[i].width);
        EXPECT_DOUBLE_EQ(back[i].fov_deg, cams[i].fov_deg);
    }
    s = makeViewSet(dir + "/missing.json", box(), {}, &back);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("missing.json"), std::string::npos) << s.message;
    ibvr::test::writeFileBytes(dir + "/bad.json", "{not json");
    s = makeViewSet(dir + "/bad.json", box(), {}, &back);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("bad.json"), std::string::npos) << s.message;
}

TEST(ViewSets, BadSpecs) {
    for (const char* spec :
         {"rings:6", "rings:0:4", "rings:6:0", "rings:6:x", "rings:100:4", "rings:3:100", "sphere:0", "sphere:-3",
          "sphere:70000", "hemisphere:1.5", "cone:10", "cone:-1:5", "cone:10:5:+w", "cube:3", "", "rings:1000:0.5"}) {
        std::vector<Camera> out;
        Status s = makeViewSet(spec, box(), {}, &out);
        EXPECT_FALSE(s.ok()) << spec;
        // The library names its parameter, not a flag (Status::param says which).
        EXPECT_EQ(s.param, "views") << spec << ": " << s.message;
        EXPECT_EQ(s.message.find("--"), std::string::npos) << spec << ": " << s.message;
        EXPECT_TRUE(out.empty());
    }
    std::vector<Camera> out;
    ViewSetParams p;
    p.fov_deg = 0;
    Status s = makeViewSet("sphere:3", box(), p, &out);
    EXPECT_FALSE(s.ok());
    EXPECT_EQ(s.param, "fov_deg");
}

TEST(Parsers, Vec3SizePlane) {
    double v[3];
    ASSERT_TRUE(parseVec3("1, -2.5,3e2", "eye", v).ok());
    EXPECT_EQ(v[1], -2.5);
    EXPECT_EQ(v[2], 300);
    Status s = parseVec3("1,2", "eye", v);
    EXPECT_FALSE(s.ok());
    EXPECT_EQ(s.message.rfind("eye:", 0), 0u) << s.message;
    EXPECT_EQ(s.param, "eye");
    s = parseVec3("1,nan,2", "at", v);
    EXPECT_EQ(s.message.rfind("at:", 0), 0u) << s.message;
    EXPECT_FALSE(parseVec3("1,2,3x", "up", v).ok());

    uint32_t w, h;
    ASSERT_TRUE(parseSize("640x480", &w, &h).ok());
    EXPECT_EQ(w, 640u);
    EXPECT_EQ(h, 480u);
    // Regression: the upper-case separator once left the parts pointing into a freed string.
    ASSERT_TRUE(parseSize("1024X768", &w, &h).ok());
    EXPECT_EQ(w, 1024u);
    EXPECT_EQ(h, 768u);
    for (const char* bad : {"640", "0x10", "10x", "x10", "99999x10", "10x-1", "axb"}) {
        s = parseSize(bad, &w, &h);
        EXPECT_FALSE(s.ok()) << bad;
        EXPECT_EQ(s.message.rfind("size:", 0), 0u) << s.message;
    }
    double p[4];
    ASSERT_TRUE(parsePlane("-1,0,0,0.5", p).ok());
    EXPECT_EQ(p[0], -1);
    for (const char* bad : {"1,0,0", "0,0,0,1", "1,0,0,inf"}) {
        s = parsePlane(bad, p);
        EXPECT_FALSE(s.ok()) << bad;
        EXPECT_EQ(s.message.rfind("clip:", 0), 0u) << s.message;
        EXPECT_EQ(s.param, "clip");
    }
}

}  // namespace
