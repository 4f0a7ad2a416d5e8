// samples/common/camera_options.cpp: the shared camera options (camera_options.h).
#include "camera_options.h"

#include <ibvr/formats/view_set.h>

namespace ibvr::cli {

using formats::Status;

namespace {

// A library error names its parameter (Status::param); here the flag is the name users typed.
Status asFlag(Status s) {
    if (s.ok() || s.param.empty()) return s;
    const std::string flag = s.param == "fov_deg" ? "--fov" : "--" + s.param;
    const size_t at = s.message.find(s.param);
    if (at != std::string::npos) s.message.replace(at, s.param.size(), flag);
    s.param.clear();
    return s;
}

}  // namespace

void addCameraOptions(CLI::App& app, CameraOptions* o, const CameraOptionSet& set) {
    auto def = [](const std::string& v) { return v.empty() ? std::string() : " (default " + v + ")"; };
    app.add_option("--eye", o->eye, "camera position X,Y,Z (world units)");
    app.add_option("--at", o->at, "look-at point X,Y,Z" + def(o->at));
    app.add_option("--up", o->up, "up vector X,Y,Z" + def(o->up));
    app.add_option("--fov", o->fov, "full vertical field of view in degrees (perspective; default 30)");
    app.add_option("--ortho", o->ortho, "orthographic: full view height in world units");
    app.add_option("--size", o->size, std::string(set.size_help) + def(o->size));
    if (set.views)
        app.add_option("--views", o->views,
                       "view set: rings:R:STEP, cone:HALF:STEP, sphere:N, hemisphere:N or a JSON camera file");
}

bool hasCamera(const CameraOptions& o, const CameraOptions& d) {
    return o.eye != d.eye || o.at != d.at || o.up != d.up;
}

Status parseCamera(const CameraOptions& o, uint32_t w, uint32_t h, formats::Camera* out) {
    if (o.eye.empty() || o.at.empty() || o.up.empty())
        return Status::error("a camera needs --eye, --at and --up (or give --views SPEC)");
    formats::Camera c;
    if (Status s = formats::parseVec3(o.eye, "eye", c.eye); !s.ok()) return asFlag(s);
    if (Status s = formats::parseVec3(o.at, "at", c.at); !s.ok()) return asFlag(s);
    if (Status s = formats::parseVec3(o.up, "up", c.up); !s.ok()) return asFlag(s);
    if (o.ortho < 0) return Status::error("--ortho: must be positive");
    if (o.ortho > 0 && o.fov > 0) return Status::error("give either --fov or --ortho, not both");
    if (o.ortho > 0) {
        c.ortho_height = o.ortho;
    } else {
        c.fov_deg = o.fov > 0 ? o.fov : 30.0;
        if (!(c.fov_deg < 179.0)) return Status::error("--fov: must be in (0, 179) degrees");
    }
    c.width = w;
    c.height = h;
    double n[3] = {c.at[0] - c.eye[0], c.at[1] - c.eye[1], c.at[2] - c.eye[2]};
    double cx = n[1] * c.up[2] - n[2] * c.up[1], cy = n[2] * c.up[0] - n[0] * c.up[2],
           cz = n[0] * c.up[1] - n[1] * c.up[0];
    if (n[0] * n[0] + n[1] * n[1] + n[2] * n[2] == 0) return Status::error("--eye and --at: must differ");
    if (cx * cx + cy * cy + cz * cz == 0) return Status::error("--up: parallel to the view direction");
    *out = c;
    return Status::success();
}

Status resolveCameras(const CameraOptions& o, const formats::ViewBox* box, std::vector<formats::Camera>* out,
                      bool* is_view_set, const CameraOptions& defaults) {
    out->clear();
    uint32_t w = 0, h = 0;
    if (Status s = formats::parseSize(o.size, &w, &h); !s.ok()) return asFlag(s);
    const bool have_camera = hasCamera(o, defaults);
    if (have_camera && !o.views.empty()) return Status::error("give either --eye/--at/--up or --views, not both");
    if (!o.views.empty()) {
        if (o.ortho > 0) return Status::error("--ortho is not supported with --views (view sets are perspective)");
        formats::ViewSetParams p;
        p.fov_deg = o.fov > 0 ? o.fov : 30.0;
        p.width = w;
        p.height = h;
        *is_view_set = true;
        formats::ViewBox none;
        return asFlag(formats::makeViewSet(o.views, box ? *box : none, p, out));
    }
    formats::Camera c;
    if (Status s = parseCamera(o, w, h, &c); !s.ok()) return s;
    *is_view_set = false;
    out->push_back(c);
    return Status::success();
}

}  // namespace ibvr::cli
