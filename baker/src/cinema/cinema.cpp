// baker/src/cinema/cinema.cpp: the Cinema Spec D export (ibvr/baker/cinema.h): angles, the CSV, and
// the database written under a temporary name and renamed into place.
#include <ibvr/baker/cinema.h>

#include <ibvr/formats/asset.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/file_write.h>
#include <ibvr/formats/rayslices.h>

#include <unistd.h>
#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <numbers>
#include <system_error>
#include <thread>

namespace ibvr::baker {

namespace fs = std::filesystem;
using formats::Status;

void cinemaAngles(const formats::Camera& c, double* phi, double* theta) {
    const double d[3] = {c.eye[0] - c.at[0], c.eye[1] - c.at[1], c.eye[2] - c.at[2]};
    const double r = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    constexpr double kDeg = 180.0 / std::numbers::pi;
    *theta = r > 0 ? std::asin(std::clamp(d[2] / r, -1.0, 1.0)) * kDeg : 0.0;
    double p = (d[0] != 0 || d[1] != 0) ? std::atan2(-d[1], d[0]) * kDeg : 0.0;
    if (p < 0) p += 360.0;
    if (p >= 360.0) p -= 360.0;
    *phi = p;
}

std::string cinemaFloat(double value) {
    char buf[64];
    const auto res = std::to_chars(buf, buf + sizeof buf, value);
    std::string s(buf, res.ptr);
    if (!std::isfinite(value) || s.find('.') != std::string::npos) return s;
    const size_t e = s.find('e');
    if (e == std::string::npos) return s.append(".0");
    return s.insert(e, ".0");
}

namespace {

// An RFC 4180 field: quoted (quotes doubled) only when it holds a comma, a quote or a line break.
std::string csvField(const std::string& f) {
    if (f.find_first_of(",\"\r\n") == std::string::npos) return f;
    std::string q = "\"";
    for (char ch : f) {
        if (ch == '"') q += '"';
        q += ch;
    }
    return q + "\"";
}

std::string imageName(size_t view) {
    char name[32];
    std::snprintf(name, sizeof name, "image/view_%04zu.png", view);
    return name;
}

// The key view at its full size, premultiplied float (transparent outside the crop). Signed texels
// (a fitted key view, formats::KeyViewImage::signed_texels) are clamped to a valid premultiplied
// colour (0 <= rgb <= a <= 1), as the runtime clamps its blend: an image holds no negative values.
formats::ImageRGBA fullImage(const formats::KeyViewImage& kv) {
    formats::ImageRGBA img;
    img.width = kv.width;
    img.height = kv.height;
    img.rgba.assign(size_t(kv.width) * kv.height * 4, 0.0f);
    for (uint32_t y = 0; y < kv.crop_h; ++y)
        for (uint32_t x = 0; x < kv.crop_w; ++x) {
            const uint8_t* src = &kv.rgba[(size_t(y) * kv.crop_w + x) * 4];
            float* dst = &img.rgba[((size_t(y) + kv.crop_y) * kv.width + x + kv.crop_x) * 4];
            if (!kv.signed_texels) {
                for (size_t c = 0; c < 4; ++c) dst[c] = float(src[c]) / 255.0f;
                continue;
            }
            const float a = std::clamp(float(int8_t(src[3])) / 127.0f, 0.0f, 1.0f);
            for (size_t c = 0; c < 3; ++c) dst[c] = std::clamp(float(int8_t(src[c])) / 127.0f, 0.0f, a);
            dst[3] = a;
        }
    return img;
}

}  // namespace

std::string cinemaCsv(std::span<const formats::Camera> cameras, const std::vector<std::string>& files) {
    std::string out = "phi,theta,key_view,eye_x,eye_y,eye_z,at_x,at_y,at_z,up_x,up_y,up_z,fov,ortho_height,FILE\r\n";
    for (size_t v = 0; v < cameras.size(); ++v) {
        const formats::Camera& c = cameras[v];
        double phi, theta;
        cinemaAngles(c, &phi, &theta);
        // Appended piece by piece (GCC 12 at -O3 warns falsely on long chains of +).
        std::vector<std::string> fields = {cinemaFloat(phi), cinemaFloat(theta), std::to_string(v)};
        for (const double* vec : {c.eye, c.at, c.up})
            for (int a = 0; a < 3; ++a) fields.push_back(cinemaFloat(vec[a]));
        fields.push_back(cinemaFloat(c.isOrtho() ? 0.0 : c.fov_deg));
        fields.push_back(cinemaFloat(c.isOrtho() ? c.ortho_height : 0.0));
        fields.push_back(csvField(v < files.size() ? files[v] : std::string()));
        for (size_t i = 0; i < fields.size(); ++i) {
            if (i) out.append(",");
            out.append(fields[i]);
        }
        out.append("\r\n");
    }
    return out;
}

Status writeCinemaDatabase(const std::string& asset_path, const std::string& out_arg, const CinemaParams& params,
                           CinemaReport* report) {
    std::string out_dir = out_arg;
    while (out_dir.size() > 1 && out_dir.back() == '/') out_dir.pop_back();
    if (out_dir.empty()) return Status::error("-o: the database directory is empty");
    std::error_code ec;
    const bool replace = fs::exists(out_dir, ec);
    if (replace && !(fs::is_directory(out_dir, ec) && fs::is_regular_file(out_dir + "/data.csv", ec)))
        return Status::error(out_dir +
                             ": output: exists and is not a Cinema database (no data.csv); remove it or "
                             "choose another name");
    formats::AssetReader reader;
    if (Status s = reader.openFile(asset_path); !s.ok()) return s;
    if (Status s = reader.verify(); !s.ok()) return s;  // every byte, before anything is written
    const uint32_t views = reader.keyViewCount();
    if (views == 0) return Status::error(asset_path + ": key views: the asset holds none");

    const std::string tmp = out_dir + ".partial-" + std::to_string(::getpid());
    fs::remove_all(tmp, ec);
    auto fail = [&](Status s) {
        fs::remove_all(tmp, ec);
        return s;
    };
    for (const std::string& d : {tmp, tmp + "/image"}) {
        if (params.before_write) params.before_write(d);
        if (!fs::create_directory(d, ec))
            return fail(Status::error(d + ": output: cannot create directory: " + ec.message()));
    }

    std::vector<std::string> files(views);
    for (uint32_t v = 0; v < views; ++v) files[v] = imageName(v);
    std::mutex decode_mutex, progress_mutex;
    std::atomic<uint32_t> next{0}, done{0};
    std::atomic<uint64_t> bytes{0};
    Status first_error = Status::success();
    std::mutex error_mutex;
    auto worker = [&] {
        formats::KeyViewImage kv;
        for (;;) {
            const uint32_t v = next.fetch_add(1);
            if (v >= views) return;
            {
                std::lock_guard<std::mutex> lock(error_mutex);
                if (!first_error.ok()) return;
            }
            Status s;
            {
                std::lock_guard<std::mutex> lock(decode_mutex);  // one reader, one decode at a time
                s = reader.decodeKeyView(v, &kv);
            }
            const std::string path = tmp + "/" + files[v];
            if (s.ok()) {
                if (params.before_write) params.before_write(path);
                s = formats::writePngRGBA(path, fullImage(kv), 8, formats::kPngSmall, false);
            }
            if (!s.ok()) {
                std::lock_guard<std::mutex> lock(error_mutex);
                if (first_error.ok()) first_error = s;
                return;
            }
            bytes += fs::file_size(path, ec);
            const uint32_t n = done.fetch_add(1) + 1;
            if (params.progress) {
                std::lock_guard<std::mutex> lock(progress_mutex);
                params.progress(n, views);
            }
        }
    };
    const unsigned threads =
        std::max(1u, std::min(params.threads ? params.threads : std::thread::hardware_concurrency(), views));
    std::vector<std::thread> pool;
    try {
        for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
    } catch (const std::system_error&) {
        // Fewer threads only cost time.
    }
    worker();
    for (auto& t : pool) t.join();
    if (!first_error.ok()) return fail(first_error);

    const std::string csv = cinemaCsv(reader.cameras(), files);
    if (params.before_write) params.before_write(tmp + "/data.csv");
    if (Status s = formats::writeFileAtomic(tmp + "/data.csv", csv.data(), csv.size(), false); !s.ok()) return fail(s);
    if (Status s = formats::syncFileSystem(tmp); !s.ok()) return fail(s);
    // Into place: an older database at out_dir moves aside first and goes once the new one is there.
    const std::string old = out_dir + ".old-" + std::to_string(::getpid());
    if (replace) {
        fs::remove_all(old, ec);
        fs::rename(out_dir, old, ec);
        if (ec) return fail(Status::error(out_dir + ": output: cannot replace it: " + ec.message()));
    }
    fs::rename(tmp, out_dir, ec);
    if (ec) {
        if (replace) fs::rename(old, out_dir, ec);
        return fail(Status::error(out_dir + ": output: cannot rename the new database into place: " + ec.message()));
    }
    if (replace) fs::remove_all(old, ec);
    if (report) {
        report->views = views;
        report->image_bytes = bytes.load();
    }
    return Status::success();
}

}  // namespace ibvr::baker
