// tests/samples/test_orbit_camera.cpp: the viewer's orbit / pan / zoom controls against closed forms.
#include <orbit_camera.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace ibvr::view;

namespace {

OrbitCamera frontCamera() {
    OrbitCamera c;
    c.eye = {0, -5, 0};
    c.at = {0, 0, 0};
    c.up = {0, 0, 1};
    c.fov_deg = 30;
    return c;
}

void expectNear(const glm::dvec3& a, const glm::dvec3& b, double tol = 1e-9) {
    EXPECT_NEAR(a.x, b.x, tol);
    EXPECT_NEAR(a.y, b.y, tol);
    EXPECT_NEAR(a.z, b.z, tol);
}

}  // namespace

TEST(OrbitCamera, HorizontalDragRotatesAboutUpAndKeepsDistance) {
    OrbitCamera c = frontCamera();
    // 90 / 0.4 = 225 pixels = a quarter turn; dragging right moves the eye to -x.
    OrbitCamera r = orbit(c, 90.0 / kOrbitDegPerPixel, 0);
    expectNear(r.eye, {-5, 0, 0}, 1e-9);
    expectNear(r.at, c.at);
    EXPECT_NEAR(glm::length(r.eye - r.at), 5.0, 1e-12);
}

TEST(OrbitCamera, VerticalDragRaisesElevationAndStopsShortOfThePole) {
    OrbitCamera c = frontCamera();
    OrbitCamera r = orbit(c, 0, 30.0 / kOrbitDegPerPixel);
    EXPECT_NEAR(r.eye.z, 5.0 * std::sin(glm::radians(30.0)), 1e-9);
    EXPECT_NEAR(glm::length(r.eye - r.at), 5.0, 1e-12);
    OrbitCamera top = orbit(c, 0, 10000);
    double elev = glm::degrees(std::asin(top.eye.z / 5.0));
    EXPECT_NEAR(elev, 90.0 - kPoleMarginDeg, 1e-9);
    OrbitCamera bottom = orbit(c, 0, -10000);
    EXPECT_NEAR(glm::degrees(std::asin(bottom.eye.z / 5.0)), -(90.0 - kPoleMarginDeg), 1e-9);
}

TEST(OrbitCamera, OrbitRoundTripReturnsToStart) {
    OrbitCamera c = frontCamera();
    OrbitCamera r = orbit(orbit(c, 37, 21), -37, 0);
    r = orbit(r, 0, -21);
    expectNear(r.eye, c.eye, 1e-9);
}

TEST(OrbitCamera, PanMovesEyeAndTargetTogetherByWorldPerPixel) {
    OrbitCamera c = frontCamera();
    const double h = 400;
    OrbitCamera r = pan(c, 100, 0, h);
    // View height at the target = 2 * 5 * tan(15 deg); 100 px of 400 is a quarter of it.
    double expected = 2 * 5 * std::tan(glm::radians(15.0)) * 100 / h;
    // U = N x up = (0,1,0) x (0,0,1) = (1,0,0); content follows the cursor so the camera moves -U.
    expectNear(r.at, {-expected, 0, 0});
    expectNear(r.eye - r.at, c.eye - c.at);
    OrbitCamera up = pan(c, 0, 100, h);
    expectNear(up.at, {0, 0, expected});
}

TEST(OrbitCamera, PanOrthoUsesViewHeight) {
    OrbitCamera c = frontCamera();
    c.ortho_height = 2.0;
    OrbitCamera r = pan(c, 0, 50, 100);
    expectNear(r.at, {0, 0, 1.0});
}

TEST(OrbitCamera, ZoomScalesDistanceAndClamps) {
    OrbitCamera c = frontCamera();
    OrbitCamera in = zoom(c, 1, 0.1, 100);
    EXPECT_NEAR(glm::length(in.eye - in.at), 4.5, 1e-12);
    OrbitCamera out = zoom(c, -2, 0.1, 100);
    EXPECT_NEAR(glm::length(out.eye - out.at), 5.0 / 0.81, 1e-12);
    OrbitCamera clamped = zoom(c, 1000, 1.0, 100);
    EXPECT_NEAR(glm::length(clamped.eye - clamped.at), 1.0, 1e-12);
    // Direction is unchanged.
    expectNear(glm::normalize(in.eye - in.at), {0, -1, 0});
}

TEST(OrbitCamera, CameraConversionRoundTrips) {
    OrbitCamera c = frontCamera();
    c.fov_deg = 40;
    ibvr::formats::Camera k = toCamera(c, 320, 200);
    EXPECT_EQ(k.width, 320u);
    EXPECT_EQ(k.height, 200u);
    OrbitCamera back = fromCamera(k);
    expectNear(back.eye, c.eye);
    expectNear(back.at, c.at);
    EXPECT_EQ(back.fov_deg, 40);
}
