// tests/formats/test_rayslices.cpp: views.json of ray-slice sets and view sets, camera JSON
// (formats/RAYSLICES.md): round trips and validation of every field.
#include "test_util.h"

#include <ibvr/formats/rayslices.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>

using namespace ibvr::formats;
using nlohmann::json;

namespace {

Camera testCamera(bool ortho = false) {
    Camera c;
    c.eye[0] = 0.1;
    c.eye[1] = -5.000000000000001;
    c.eye[2] = 2;
    c.at[0] = 0;
    c.at[1] = 0;
    c.at[2] = 1.0 / 3.0;
    c.up[2] = 1;
    c.up[1] = 0;
    c.fov_deg = 31.7;
    c.ortho_height = ortho ? 2.25 : 0.0;
    c.width = 6;
    c.height = 4;
    return c;
}

RaySliceSet testSet() {
    RaySliceSet set;
    set.metadata_json = R"({"generator":"test","step":0.005})";
    for (int v = 0; v < 2; ++v) {
        RaySliceSetView view;
        view.camera = testCamera(v == 1);
        for (int k = 0; k < 3; ++k)
            view.slices.push_back(
                {4.0 + 0.5 * k, "view_000" + std::to_string(v) + "/slice_0" + std::to_string(k) + ".png"});
        set.views.push_back(view);
    }
    return set;
}

json testJson() {
    std::string text;
    EXPECT_TRUE(rayslicesToJson(testSet(), &text).ok());
    return json::parse(text);
}

std::string parseError(const json& j) {
    RaySliceSet out;
    Status s = parseRaySliceSetJson(j.dump(), "d/views.json", &out);
    return s.ok() ? std::string() : s.message;
}

bool sameCamera(const Camera& a, const Camera& b) {
    return std::memcmp(a.eye, b.eye, sizeof a.eye) == 0 && std::memcmp(a.at, b.at, sizeof a.at) == 0 &&
           std::memcmp(a.up, b.up, sizeof a.up) == 0 && a.isOrtho() == b.isOrtho() &&
           (a.isOrtho() ? a.ortho_height == b.ortho_height : a.fov_deg == b.fov_deg) && a.width == b.width &&
           a.height == b.height;
}

}  // namespace

TEST(RaySlices, WriteReadRoundTrip) {
    const std::string dir = ibvr::test::makeTempDir("rs_roundtrip");
    const RaySliceSet in = testSet();
    ASSERT_TRUE(writeRaySliceSetJson(dir, in).ok());
    RaySliceSet out;
    Status s = readRaySliceSet(dir, &out);
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_EQ(out.views.size(), 2u);
    EXPECT_EQ(json::parse(out.metadata_json), json::parse(in.metadata_json));
    for (size_t v = 0; v < 2; ++v) {
        EXPECT_TRUE(sameCamera(out.views[v].camera, in.views[v].camera)) << v;
        ASSERT_EQ(out.views[v].slices.size(), 3u);
        for (size_t k = 0; k < 3; ++k) {
            EXPECT_EQ(out.views[v].slices[k].depth, in.views[v].slices[k].depth);
            EXPECT_EQ(out.views[v].slices[k].file, in.views[v].slices[k].file);
        }
    }
}

TEST(RaySlices, DocumentShapeMatchesTheSpec) {
    const json j = testJson();
    EXPECT_EQ(j["format"], "ibvr-rayslices");
    EXPECT_EQ(j["version"], 1);
    const json& v0 = j["views"][0];
    EXPECT_TRUE(v0.contains("eye") && v0.contains("at") && v0.contains("up") && v0.contains("fov_deg"));
    EXPECT_FALSE(v0.contains("ortho_height"));
    EXPECT_TRUE(j["views"][1].contains("ortho_height"));
    EXPECT_FALSE(j["views"][1].contains("fov_deg"));
    EXPECT_EQ(v0["slices"][1]["depth"], 4.5);
    EXPECT_EQ(v0["slices"][1]["file"], "view_0000/slice_01.png");
}

TEST(RaySlices, MissingFieldsAreNamed) {
    struct Case {
        const char* pointer;
        const char* expect;
    };
    const Case cases[] = {
        {"/views/0/slices/1/depth", "field 'views[0].slices[1].depth': missing"},
        {"/views/1/slices/2/file", "field 'views[1].slices[2].file': missing"},
        {"/views/0/eye", "field 'views[0].eye': missing"},
        {"/views/1/width", "field 'views[1].width': missing"},
        {"/views/0/fov_deg", "field 'views[0]': needs exactly one of 'fov_deg'"},
        {"/views/0/slices", "field 'views[0].slices': missing"},
        {"/views", "field 'views': missing"},
        {"/format", "field 'format'"},
        {"/version", "field 'version'"},
    };
    for (const Case& c : cases) {
        json j = testJson();
        json::json_pointer p(c.pointer);
        j[p.parent_pointer()].erase(p.back());
        EXPECT_EQ(parseError(j).find(std::string("d/views.json: ") + c.expect), 0u)
            << c.pointer << ": " << parseError(j);
    }
}

TEST(RaySlices, BadValuesAreRejected) {
    auto expectError = [](json j, const std::string& expect) {
        std::string m = parseError(j);
        EXPECT_NE(m.find(expect), std::string::npos) << "expected '" << expect << "', got '" << m << "'";
    };
    json j = testJson();
    j["views"][0]["slices"][2]["depth"] = 4.5;  // equal to the previous
    expectError(j, "field 'views[0].slices[2].depth': 4.5 is not greater than the previous depth 4.5");
    j = testJson();
    j["views"][1]["slices"][1]["depth"] = 3.0;  // decreasing
    expectError(j, "field 'views[1].slices[1].depth'");
    j = testJson();
    j["views"][0]["slices"][0]["depth"] = -1.0;  // behind a perspective eye
    expectError(j, "behind the eye");
    j = testJson();
    j["views"][1]["slices"][0]["depth"] = -1.0;  // fine for an orthographic camera
    EXPECT_EQ(parseError(j), "");
    j = testJson();
    j["views"][0]["slices"][0]["depth"] = "4";
    expectError(j, "depth': not a number");
    j = testJson();
    j["views"][0]["width"] = 0;
    expectError(j, "field 'views[0].width'");
    j = testJson();
    j["views"][0]["width"] = 6.5;
    expectError(j, "field 'views[0].width': not an integer");
    j = testJson();
    j["views"][0]["fov_deg"] = 180;
    expectError(j, "field 'views[0].fov_deg'");
    j = testJson();
    j["views"][1]["ortho_height"] = 0;
    expectError(j, "field 'views[1].ortho_height': must be > 0");
    j = testJson();
    j["views"][0]["up"] = {0, 5.1, -1.9};  // parallel to at - eye
    j["views"][0]["at"] = {0.1, 0.1, 0};
    j["views"][0]["eye"] = {0.1, -5.0, 1.9};
    expectError(j, "parallel to the view direction");
    j = testJson();
    j["views"][0]["eye"] = {1, 2};
    expectError(j, "field 'views[0].eye': not an array of 3 numbers");
    j = testJson();
    j["views"][0]["slices"] = json::array();
    expectError(j, "no slices");
    j = testJson();
    j["views"][1]["slices"][0]["file"] = j["views"][0]["slices"][0]["file"];
    expectError(j, "is used twice");
    j = testJson();
    j["version"] = 2;
    expectError(j, "field 'version': 2 is not supported");
    j = testJson();
    j["metadata"] = 3;
    expectError(j, "field 'metadata': not an object");
}

TEST(RaySlices, FileNamesCannotLeaveTheDirectory) {
    for (const char* bad : {"../x.png", "/abs/x.png", "a/../../x.png", "a/./x.png", "a//x.png", "x.txt", "", ".png",
                            "a/.png", "x\\..\\y.png", "x y.png", "sub/", "x.png/"}) {
        EXPECT_FALSE(isSafeRelativePngName(bad)) << bad;
        json j = testJson();
        j["views"][0]["slices"][0]["file"] = bad;
        EXPECT_NE(parseError(j).find("field 'views[0].slices[0].file'"), std::string::npos) << bad;
    }
    for (const char* good : {"x.png", "view_0001/slice_03.PNG", "a.b-c_d.png"})
        EXPECT_TRUE(isSafeRelativePngName(good)) << good;
}

TEST(RaySlices, HostileDocumentsAreRejected) {
    RaySliceSet out;
    std::string deep(100000, '[');
    EXPECT_NE(parseRaySliceSetJson(deep, "d.json", &out).message.find("nests deeper"), std::string::npos);
    EXPECT_NE(parseRaySliceSetJson("{\"views\": [", "d.json", &out).message.find("invalid JSON"), std::string::npos);
    EXPECT_NE(parseRaySliceSetJson("[]", "d.json", &out).message.find("not an object"), std::string::npos);
    RaySliceLimits l;
    l.max_views = 1;
    EXPECT_NE(parseRaySliceSetJson(testJson().dump(), "d.json", &out, l).message.find("exceed limit 1"),
              std::string::npos);
    l = {};
    l.max_image_pixels = 10;
    EXPECT_NE(parseRaySliceSetJson(testJson().dump(), "d.json", &out, l).message.find("exceed limit 10"),
              std::string::npos);
    l = {};
    l.max_json_bytes = 10;
    EXPECT_NE(parseRaySliceSetJson(testJson().dump(), "d.json", &out, l).message.find("exceed limit 10"),
              std::string::npos);
    Status s = readRaySliceSet("/nonexistent", &out);
    EXPECT_NE(s.message.find("/nonexistent/views.json"), std::string::npos) << s.message;
}

TEST(RaySlices, WriterRejectsInvalidSets) {
    const std::string dir = ibvr::test::makeTempDir("rs_bad");
    RaySliceSet set = testSet();
    set.views[0].slices[1].file = "../escape.png";
    Status s = writeRaySliceSetJson(dir, set);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("views[0].slices[1].file"), std::string::npos) << s.message;
    EXPECT_FALSE(std::filesystem::exists(dir + "/views.json"));
    set = testSet();
    set.metadata_json = "[1]";
    EXPECT_FALSE(writeRaySliceSetJson(dir, set).ok());
}

TEST(RaySlices, SliceImagesAreReadAndSizeChecked) {
    const std::string dir = ibvr::test::makeTempDir("rs_images");
    RaySliceSet set = testSet();
    std::filesystem::create_directories(dir + "/view_0000");
    ImageRGBA img;
    img.width = 6;
    img.height = 4;
    img.rgba.assign(6 * 4 * 4, 0.25f);
    ASSERT_TRUE(writePngRGBA(dir + "/" + set.views[0].slices[0].file, img, 16).ok());
    img.width = 5;
    img.rgba.resize(5 * 4 * 4);
    ASSERT_TRUE(writePngRGBA(dir + "/" + set.views[0].slices[1].file, img, 8).ok());
    ImageRGBA out;
    Status s = readSliceImage(dir, set, 0, 0, &out);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_NEAR(out.rgba[0], 0.25f, 1e-4f);
    s = readSliceImage(dir, set, 0, 1, &out);
    EXPECT_NE(s.message.find("is 5x4, but its view's camera"), std::string::npos) << s.message;
    EXPECT_FALSE(readSliceImage(dir, set, 0, 2, &out).ok());  // missing file
    EXPECT_FALSE(readSliceImage(dir, set, 5, 0, &out).ok());
}

// ---- Camera lists ---------------------------------------------------------------------------------

TEST(CameraJson, RoundTripIsExact) {
    std::vector<Camera> in = {testCamera(false), testCamera(true)};
    in[0].eye[0] = 0.1 + 0.2;  // not representable in short decimal
    std::vector<Camera> out;
    Status s = camerasFromJson(camerasToJson(in), "c.json", &out);
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_EQ(out.size(), 2u);
    for (size_t i = 0; i < 2; ++i) EXPECT_TRUE(sameCamera(in[i], out[i])) << i;
}

TEST(CameraJson, AcceptsListsViewSetsAndRaySliceSets) {
    const std::string cam = R"({"eye":[0,-5,0],"at":[0,0,0],"up":[0,0,1],"fov_deg":30,"width":8,"height":4})";
    std::vector<Camera> out;
    ASSERT_TRUE(camerasFromJson("[" + cam + "," + cam + "]", "c.json", &out).ok());
    EXPECT_EQ(out.size(), 2u);
    ASSERT_TRUE(camerasFromJson(R"({"cameras":[)" + cam + "]}", "c.json", &out).ok());
    EXPECT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].width, 8u);
    std::string rs;
    ASSERT_TRUE(rayslicesToJson(testSet(), &rs).ok());
    ASSERT_TRUE(camerasFromJson(rs, "views.json", &out).ok());
    EXPECT_EQ(out.size(), 2u);
    EXPECT_TRUE(out[1].isOrtho());
    const std::vector<Camera> cams = {testCamera(), testCamera(true)};
    const std::string vs = viewSetToJson(cams, {"view_0000.png", "view_0001.png"});
    ASSERT_TRUE(camerasFromJson(vs, "views.json", &out).ok());
    EXPECT_TRUE(sameCamera(out[1], cams[1]));
    EXPECT_EQ(json::parse(vs)["views"][1]["file"], "view_0001.png");
}

TEST(CameraJson, RejectsBadCameras) {
    auto error = [](const std::string& text) {
        std::vector<Camera> out;
        Status s = camerasFromJson(text, "c.json", &out);
        return s.ok() ? std::string() : s.message;
    };
    EXPECT_NE(error("[]").find("no cameras"), std::string::npos);
    EXPECT_NE(error("{}").find("field 'views': missing"), std::string::npos);
    EXPECT_NE(error("[{\"eye\":[0,0,1],\"at\":[0,0,0],\"up\":[0,1,0],\"fov_deg\":30,\"ortho_height\":2,\"width\":4,"
                    "\"height\":4}]")
                  .find("exactly one of"),
              std::string::npos);
    EXPECT_NE(error("[{\"eye\":[0,0,1],\"at\":[0,0,1],\"up\":[0,1,0],\"fov_deg\":30,\"width\":4,\"height\":4}]")
                  .find("field '[0].at': equals eye"),
              std::string::npos);
    EXPECT_NE(error("[{\"eye\":[0,0,1],\"at\":[0,0,0],\"up\":[0,1,0],\"fov_deg\":30,\"width\":-4,\"height\":4}]")
                  .find("field '[0].width': -4 is not positive"),
              std::string::npos);
    EXPECT_NE(error("not json").find("c.json: invalid JSON"), std::string::npos);
}

TEST(ViewSetJson, WriterChecksNamesAndCameras) {
    const std::string dir = ibvr::test::makeTempDir("viewset");
    const std::vector<Camera> cams = {testCamera()};
    EXPECT_FALSE(writeViewSetJson(dir, cams, {"../a.png"}).ok());
    EXPECT_FALSE(writeViewSetJson(dir, cams, {"a.png", "b.png"}).ok());
    ASSERT_TRUE(writeViewSetJson(dir, cams, {"view_0000.png"}).ok());
    std::vector<Camera> out;
    ASSERT_TRUE(camerasFromJson(ibvr::test::readFileBytes(dir + "/views.json"), "views.json", &out).ok());
    EXPECT_TRUE(sameCamera(out[0], cams[0]));
}

// The optional per-view content_depth file (RAYSLICES.md §2.2): written, read back, and only
// accepted with front slices, with a safe name used once.
TEST(RaySlices, ContentDepthFieldIsCheckedAndRoundTrips) {
    RaySliceSet set;
    RaySliceSetView v;
    v.camera.eye[1] = -5;
    v.camera.width = v.camera.height = 4;
    v.slices = {{4.0, "view_0000/slice_000.png", "view_0000/front_000.png"}};
    v.content_depth = "view_0000/content_depth.png";
    set.views.push_back(v);
    std::string text;
    ASSERT_TRUE(rayslicesToJson(set, &text).ok());
    RaySliceSet back;
    Status s = parseRaySliceSetJson(text, "views.json", &back);
    ASSERT_TRUE(s.ok()) << s.message;
    EXPECT_EQ(back.views[0].content_depth, v.content_depth);
    auto fails = [&](RaySliceSetView bad, const std::string& what) {
        RaySliceSet b;
        b.views.push_back(std::move(bad));
        std::string t;
        const Status w = rayslicesToJson(b, &t);
        EXPECT_FALSE(w.ok());
        EXPECT_NE(w.message.find(what), std::string::npos) << w.message;
    };
    RaySliceSetView no_fronts = v;
    no_fronts.slices[0].front.clear();
    fails(no_fronts, "content_depth': given, but the view has no front slices");
    RaySliceSetView unsafe = v;
    unsafe.content_depth = "../depth.png";
    fails(unsafe, "content_depth': \"../depth.png\" is not a relative .png name");
    RaySliceSetView twice = v;
    twice.content_depth = twice.slices[0].file;
    fails(twice, "is used twice");
    std::string wrong = text;
    wrong.replace(wrong.find("\"view_0000/content_depth.png\""), 29, "17");
    s = parseRaySliceSetJson(wrong, "views.json", &back);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message.find("content_depth': not a string"), std::string::npos) << s.message;
}
