// samples/view/view_panels.cpp: the stats overlay and the clip-plane panel (Dear ImGui; viewer.h).
#include "viewer.h"

#include <imgui.h>

#include <cmath>
#include <cstdio>

namespace ibvr::view {

Plane ClipPanel::plane() const {
    const double az = azimuth * M_PI / 180, el = elevation * M_PI / 180;
    const double n[3] = {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
    const double s = flip ? -1 : 1;
    const double d = -(n[0] * centre[0] + n[1] * centre[1] + n[2] * centre[2] + offset);
    return {s * n[0], s * n[1], s * n[2], s * d};
}

std::string planesText(const std::vector<Plane>& planes) {
    if (planes.empty()) return "none";
    std::string out;
    for (const Plane& p : planes) {
        char buf[128];
        std::snprintf(buf, sizeof buf, "%s%.4g,%.4g,%.4g,%.4g", out.empty() ? "" : "  ", p[0], p[1], p[2], p[3]);
        out += buf;
    }
    return out;
}

void drawStatsWindow(Viewer& v, const ibvr_frame_stats& stats, double fps, double frame_ms) {
    ImGui::SetNextWindowPos(ImVec2(8, 8), ImGuiCond_Always);
    ImGui::SetNextWindowBgAlpha(0.6f);
    ImGui::Begin("stats", nullptr,
                 ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize |
                     ImGuiWindowFlags_NoFocusOnAppearing | ImGuiWindowFlags_NoNav | ImGuiWindowFlags_NoMove);
    ImGui::Text("%.1f fps  %.2f ms/frame  (ibvr draw %.2f ms)", fps, frame_ms, v.last_draw_ms);
    ImGui::Text("%s", v.gl_description.c_str());
    ImGui::Separator();
    ImGui::Text("views %u  vertices %u  triangles %u  bsp nodes %u", v.info.view_count, v.info.vertex_count,
                v.info.triangle_count, v.info.bsp_node_count);
    ImGui::Text("asset %.1f MB, key views %.1f MB on GPU if all resident", double(v.info.file_bytes) / 1e6,
                double(v.info.key_view_texture_bytes) / 1e6);
    ImGui::Text("drawn: %u triangles, %u views blended", stats.triangles_drawn, stats.views_used);
    if (v.last_recut_seconds >= 0)
        ImGui::Text("re-cut: %.1f s  (clip planes: %s)", v.last_recut_seconds, planesText(v.planes).c_str());
    else if (v.job)
        ImGui::TextUnformatted("re-cut: running...");
    ImGui::Text("resident %u / %u slots (%.1f MB)  uploads %u (%u ahead)  fallbacks %u  failed %u",
                stats.resident_views, stats.slot_count, double(stats.texture_bytes) / 1e6, stats.uploads,
                stats.prefetched, stats.fallbacks, stats.failed_views);
    ImGui::Text("frame %s: %u of %u wanted views resident", stats.frame_complete ? "complete" : "incomplete",
                stats.views_wanted - stats.views_missing, stats.views_wanted);
    ImGui::Separator();
    ImGui::Checkbox("proxy wireframe (W)", &v.show_wireframe);
    ImGui::Checkbox("key-view cameras (C)", &v.show_cameras);
    ImGui::Checkbox("clip plane panel (P)", &v.clip.open);
    ImGui::Checkbox("depth correction (D)", &v.depth_correction);
    ImGui::Checkbox("bicubic lookups (B)", &v.cubic);
    ImGui::ColorEdit3("background", v.background, ImGuiColorEditFlags_NoInputs);
    ImGui::TextDisabled(
        "drag: orbit | right/middle drag: pan | wheel: zoom | R reset | S screenshot | P clip | H hide");
    ImGui::End();
}

namespace {

// The plane's controls: axis presets, the normal's two angles, the offset and the kept side.
void drawPlaneControls(ClipPanel& c) {
    struct Preset {
        const char* name;
        float az, el;
    };
    const Preset presets[] = {{"+X", 0, 0},   {"-X", 180, 0}, {"+Y", 90, 0},
                              {"-Y", -90, 0}, {"+Z", 0, 90},  {"-Z", 0, -90}};
    for (const Preset& p : presets) {
        if (ImGui::Button(p.name)) c.azimuth = p.az, c.elevation = p.el;
        ImGui::SameLine();
    }
    ImGui::TextUnformatted("normal");
    ImGui::SliderFloat("azimuth", &c.azimuth, -180, 180, "%.1f deg");
    ImGui::SliderFloat("elevation", &c.elevation, -90, 90, "%.1f deg");
    ImGui::SliderFloat("offset", &c.offset, float(-c.radius), float(c.radius), "%.3g");
    ImGui::Checkbox("keep the other side", &c.flip);
    const Plane p = c.plane();
    ImGui::Text("--clip=%.4g,%.4g,%.4g,%.4g", p[0], p[1], p[2], p[3]);
}

void drawJobProgress(RecutJob& job) {
    std::string stage;
    uint64_t done = 0, total = 1;
    {
        std::lock_guard<std::mutex> lock(job.mutex);
        stage = job.stage;
        done = job.done;
        total = job.total;
    }
    char label[96];
    std::snprintf(label, sizeof label, "%s %llu/%llu", stage.c_str(), static_cast<unsigned long long>(done),
                  static_cast<unsigned long long>(total));
    ImGui::SameLine();
    if (ImGui::Button("Cancel")) job.cancel = true;
    ImGui::ProgressBar(float(double(done) / double(total)), ImVec2(260, 0), label);
}

}  // namespace

void drawClipPanel(Viewer& v) {
    ImGui::SetNextWindowPos(ImVec2(8, 200), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowBgAlpha(0.75f);
    if (!ImGui::Begin("clip plane (P)", &v.clip.open, ImGuiWindowFlags_AlwaysAutoResize)) {
        ImGui::End();
        return;
    }
    if (!v.recut_unavailable.empty()) {
        ImGui::TextWrapped("Re-cutting is off: %s", v.recut_unavailable.c_str());
        ImGui::End();
        return;
    }
    ClipPanel& c = v.clip;
    const bool busy = v.job != nullptr;
    ImGui::Checkbox("clip plane", &c.use_plane);
    if (c.use_plane) drawPlaneControls(c);
    ImGui::BeginDisabled(busy);
    if (ImGui::Button(c.use_plane ? "Re-cut" : "Re-cut without planes"))
        startRecut(v, c.use_plane ? std::vector<Plane>{c.plane()} : std::vector<Plane>{});
    ImGui::EndDisabled();
    if (busy) drawJobProgress(*v.job);
    ImGui::Text("shown: %s", planesText(v.planes).c_str());
    if (v.last_recut_seconds >= 0) ImGui::Text("last re-cut: %.1f s", v.last_recut_seconds);
    if (!v.recut_error.empty()) ImGui::TextWrapped("re-cut failed: %s", v.recut_error.c_str());
    ImGui::End();
}

}  // namespace ibvr::view
