// baker/src/volume/demo_volume.cpp: the demo head phantom on the 3-D Shepp-Logan geometry (see demo_volume.h).
#include <ibvr/baker/demo_volume.h>

#include <algorithm>
#include <cmath>

namespace ibvr::baker {

namespace {

struct Ellipsoid {
    double value;       // contribution to the stored value (0..255 scale), see demo_volume.h
    double a, b, c;     // semi-axes along the ellipsoid's own x, y, z
    double x0, y0, z0;  // centre
    double phi_deg;     // rotation about z
};

// Kak & Slaney 3-D geometry; values chosen so every structure has a band of its own (skull 60,
// brain 140, frontal 190, lesions 240) and the edges between structures that touch cross no other
// band (modified Shepp-Logan intensities in the comments, for reference).
constexpr Ellipsoid kEllipsoids[] = {
    {60, 0.6900, 0.920, 0.810, 0.00, 0.0000, 0.00, 0},      // skull, outer surface (SL +1.0)
    {80, 0.6624, 0.874, 0.780, 0.00, -0.0184, 0.00, 0},     // brain (SL -0.8)
    {-140, 0.1100, 0.310, 0.220, 0.22, 0.0000, 0.00, -18},  // right ventricle (SL -0.2)
    {-140, 0.1600, 0.410, 0.280, -0.22, 0.0000, 0.00, 18},  // left ventricle (SL -0.2)
    {50, 0.2100, 0.250, 0.410, 0.00, 0.3500, -0.15, 0},     // frontal structure (SL +0.1)
    {100, 0.0460, 0.046, 0.050, 0.00, 0.1000, 0.25, 0},     // lesions (SL +0.1 each) ...
    {100, 0.0460, 0.046, 0.050, 0.00, -0.1000, 0.25, 0},   {100, 0.0460, 0.023, 0.050, -0.08, -0.6050, 0.00, 0},
    {100, 0.0230, 0.023, 0.020, 0.00, -0.6060, 0.00, 0},   {100, 0.0230, 0.046, 0.020, 0.06, -0.6050, 0.00, 0},
};

double smoothstep01(double t) {
    t = std::clamp(t, 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

// Coverage of point q (relative to the centre, in the ellipsoid's frame) by the ellipsoid, blended
// over `edge` around the surface using the first-order signed distance (s - 1) / |grad s|.
double coverage(const Ellipsoid& e, double x, double y, double z, double edge) {
    const double ux = x / e.a, uy = y / e.b, uz = z / e.c;
    const double s2 = ux * ux + uy * uy + uz * uz;
    if (edge <= 0) return s2 <= 1.0 ? 1.0 : 0.0;
    const double s = std::sqrt(s2);
    if (s < 0.5) return 1.0;  // well inside: the distance estimate is not needed
    const double gx = ux / e.a, gy = uy / e.b, gz = uz / e.c;
    const double grad = std::sqrt(gx * gx + gy * gy + gz * gz) / s;
    const double sd = (s - 1.0) / grad;
    return smoothstep01(0.5 - sd / edge);
}

}  // namespace

double demoPhantomValue(const double p[3], double edge) {
    double v = 0;
    for (const Ellipsoid& e : kEllipsoids) {
        const double qx = p[0] - e.x0, qy = p[1] - e.y0, qz = p[2] - e.z0;
        const double reach = std::max({e.a, e.b, e.c}) + edge;
        if (std::fabs(qx) > reach || std::fabs(qy) > reach || std::fabs(qz) > reach) continue;
        const double phi = e.phi_deg * (3.14159265358979323846 / 180.0);
        const double cp = std::cos(phi), sp = std::sin(phi);
        // Into the ellipsoid's frame: rotate by -phi about z.
        const double x = cp * qx + sp * qy, y = -sp * qx + cp * qy;
        v += e.value * coverage(e, x, y, qz, edge);
    }
    return v;
}

Status makeDemoVolume(int size, std::unique_ptr<Volume>* out) {
    if (size < kDemoMinSize || size > kDemoMaxSize)
        return Status::paramError("size", "demo-volume: size: " + std::to_string(size) + " is outside [" +
                                              std::to_string(kDemoMinSize) + ", " + std::to_string(kDemoMaxSize) + "]");
    const int64_t n = size;
    VolumeInfo info;
    info.dims = {n, n, n};
    const double h = kDemoBoxMm / double(n - 1);
    info.spacing = {h, h, h};
    info.origin = {-0.5 * kDemoBoxMm, -0.5 * kDemoBoxMm, -0.5 * kDemoBoxMm};
    info.source_type = ScalarType::UInt8;
    info.source = "demo: 3-D modified Shepp-Logan phantom " + std::to_string(size) + "^3";
    std::vector<float> vox(size_t(n * n * n));
    const double edge = 2.0 / double(n - 1);  // one voxel in normalised units
    float lo = 255, hi = 0;
    size_t i = 0;
    for (int64_t z = 0; z < n; ++z) {
        for (int64_t y = 0; y < n; ++y) {
            for (int64_t x = 0; x < n; ++x, ++i) {
                const double p[3] = {-1.0 + edge * double(x), -1.0 + edge * double(y), -1.0 + edge * double(z)};
                const float q = float(std::nearbyint(std::clamp(demoPhantomValue(p, edge), 0.0, 255.0)));
                vox[i] = q;
                lo = std::min(lo, q);
                hi = std::max(hi, q);
            }
        }
    }
    info.value_min = lo;
    info.value_max = hi;
    *out = std::make_unique<MemoryVolume>(std::move(info), std::move(vox));
    return Status::success();
}

}  // namespace ibvr::baker
