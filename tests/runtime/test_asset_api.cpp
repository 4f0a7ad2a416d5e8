// tests/runtime/test_asset_api.cpp: the C API without GL: opening assets (valid, corrupt,
// truncated, missing), info and cameras, versions, result strings, camera helpers, NULL handling.
#include "runtime_test_util.h"
#include "test_util.h"

#include <ibvr/formats/asset_reader.h>
#include <ibvr/ibvr.hpp>

#include <gtest/gtest.h>

#include <cstring>

using namespace ibvr::test;

namespace {

ibvr_camera makeIbvrCameraAt(double x, double y, double z) {
    ibvr_camera c{};
    c.eye[0] = x;
    c.eye[1] = y;
    c.eye[2] = z;
    c.up[1] = 1;
    c.fov_deg = 30;
    c.width = c.height = 16;
    return c;
}

std::vector<uint8_t> smallAssetBytes() {
    const std::vector<Camera> cams = {makeCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 30, 16, 12),
                                      makeCamera({1, 0, 5}, {0, 0, 0}, {0, 1, 0}, 30, 20, 10)};
    return encode(makeQuadAsset(cams, [](uint32_t, const double*) { return std::array<uint8_t, 4>{1, 2, 3, 4}; }));
}

TEST(AssetApi, OpensAndDescribesAnAsset) {
    const auto bytes = smallAssetBytes();
    AssetPtr asset = openAsset(bytes);
    ASSERT_TRUE(asset);
    ibvr_asset_info info{};
    ASSERT_EQ(ibvr_asset_get_info(asset.get(), &info), IBVR_SUCCESS);
    EXPECT_EQ(info.view_count, 2u);
    EXPECT_EQ(info.vertex_count, 81u);
    EXPECT_EQ(info.triangle_count, 128u);
    EXPECT_EQ(info.file_bytes, bytes.size());
    EXPECT_FLOAT_EQ(info.bounds_min[0], -1);
    EXPECT_FLOAT_EQ(info.bounds_max[1], 1);
    EXPECT_EQ(info.max_view_width, 20u);
    EXPECT_EQ(info.max_view_height, 12u);
    EXPECT_EQ(info.key_view_slot_bytes, uint64_t(22 * 14 * 4));
    EXPECT_EQ(info.key_view_texture_bytes, 2 * info.key_view_slot_bytes);
    ibvr_camera cam{};
    ASSERT_EQ(ibvr_asset_get_camera(asset.get(), 1, &cam), IBVR_SUCCESS);
    EXPECT_EQ(cam.eye[0], 1.0);
    EXPECT_EQ(cam.width, 20u);
    EXPECT_EQ(ibvr_asset_get_camera(asset.get(), 2, &cam), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(ibvr_asset_metadata_json(asset.get())).find("box_min"), std::string::npos);
    double n = 0, f = 0;
    ASSERT_EQ(ibvr_asset_depth_range(asset.get(), &cam, &n, &f), IBVR_SUCCESS);
    EXPECT_LT(n, 5.0);  // the quad lies at depth about 5
    EXPECT_GT(f, 5.0);
    EXPECT_GT(n, 0.0);
}

TEST(AssetApi, RejectsCorruptAssetsWithAClearMessage) {
    auto bytes = smallAssetBytes();
    // Bad identifier.
    auto bad = bytes;
    bad[1] ^= 0xff;
    ibvr_asset* asset = reinterpret_cast<ibvr_asset*>(&bad);  // must be reset to NULL on failure
    ibvr_error err{};
    EXPECT_EQ(ibvr_asset_open_memory(bad.data(), bad.size(), "bad.olf", nullptr, &asset, &err),
              IBVR_ERROR_INVALID_ASSET);
    EXPECT_EQ(asset, nullptr);
    EXPECT_EQ(std::string(err.message).rfind("bad.olf: header", 0), 0u) << err.message;
    // Every truncation of the small sections is rejected (prefixes up to the first key view).
    for (size_t len : {size_t(0), size_t(10), size_t(63), size_t(64), bytes.size() / 3, bytes.size() - 1}) {
        EXPECT_EQ(ibvr_asset_open_memory(bytes.data(), len, "cut.olf", nullptr, &asset, &err), IBVR_ERROR_INVALID_ASSET)
            << len;
        EXPECT_EQ(asset, nullptr);
        EXPECT_EQ(std::string(err.message).rfind("cut.olf: ", 0), 0u) << err.message;
    }
    // A changed byte in the proxy section (decoded at open) fails its checksum.
    ibvr::formats::AssetReader reader;
    ASSERT_TRUE(reader.openMemory(bytes.data(), bytes.size(), "x").ok());
    for (const auto& s : reader.sections())
        if (s.name == "proxy") bytes[size_t(s.offset + s.stored_size / 2)] ^= 1;
    EXPECT_EQ(ibvr_asset_open_memory(bytes.data(), bytes.size(), "flip.olf", nullptr, &asset, &err),
              IBVR_ERROR_INVALID_ASSET);
    EXPECT_NE(std::string(err.message).find("proxy"), std::string::npos) << err.message;
}

TEST(AssetApi, MissingFileIsAnIoError) {
    ibvr_asset* asset = nullptr;
    ibvr_error err{};
    EXPECT_EQ(ibvr_asset_open_file("/nonexistent/dir/x.olf", nullptr, &asset, &err), IBVR_ERROR_IO);
    EXPECT_EQ(asset, nullptr);
    EXPECT_EQ(std::string(err.message).rfind("/nonexistent/dir/x.olf: ", 0), 0u) << err.message;
}

TEST(AssetApi, OpensFromFileWithTheSameResult) {
    const auto bytes = smallAssetBytes();
    const std::string dir = makeTempDir("runtime_asset");
    const std::string path = dir + "/a.olf";
    writeFileBytes(path, std::string(bytes.begin(), bytes.end()));
    ibvr_asset* asset = nullptr;
    ibvr_error err{};
    ASSERT_EQ(ibvr_asset_open_file(path.c_str(), nullptr, &asset, &err), IBVR_SUCCESS) << err.message;
    ibvr_asset_info info{};
    ASSERT_EQ(ibvr_asset_get_info(asset, &info), IBVR_SUCCESS);
    EXPECT_EQ(info.view_count, 2u);
    ibvr_asset_destroy(asset);
}

TEST(AssetApi, CapsFromOpenInfoApply) {
    const auto bytes = smallAssetBytes();
    ibvr_asset_open_info info{};
    info.max_views = 1;
    ibvr_asset* asset = nullptr;
    ibvr_error err{};
    EXPECT_EQ(ibvr_asset_open_memory(bytes.data(), bytes.size(), "caps.olf", &info, &asset, &err),
              IBVR_ERROR_INVALID_ASSET);
    EXPECT_NE(std::string(err.message).find("limit"), std::string::npos) << err.message;
}

TEST(AssetApi, NullArgumentsAndDefaults) {
    ibvr_asset_destroy(nullptr);
    ibvr_renderer_destroy(nullptr);
    EXPECT_EQ(ibvr_asset_open_memory(nullptr, 0, nullptr, nullptr, nullptr, nullptr), IBVR_ERROR_INVALID_ARGUMENT);
    ibvr_asset* asset = nullptr;
    EXPECT_EQ(ibvr_asset_open_file(nullptr, nullptr, &asset, nullptr), IBVR_ERROR_INVALID_ARGUMENT);
    ibvr_asset_open_info half{};
    half.allocator.alloc = [](void*, size_t, size_t) -> void* { return nullptr; };
    const auto bytes = smallAssetBytes();
    EXPECT_EQ(ibvr_asset_open_memory(bytes.data(), bytes.size(), "a", &half, &asset, nullptr),
              IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(ibvr_asset_get_info(nullptr, nullptr), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_STREQ(ibvr_asset_metadata_json(nullptr), "");
    ibvr_renderer* r = nullptr;
    EXPECT_EQ(ibvr_renderer_create(nullptr, nullptr, &r, nullptr), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(ibvr_renderer_draw(nullptr, nullptr), IBVR_ERROR_INVALID_ARGUMENT);
}

TEST(AssetApi, ProxyMeshIsTheAssetsOwn) {
    const auto cams = std::vector<Camera>{makeCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 30, 16, 12)};
    const ibvr::formats::AssetData data = makeQuadAsset(cams, [](uint32_t, const double*) {
        return std::array<uint8_t, 4>{1, 2, 3, 4};
    });
    AssetPtr asset = openAsset(encode(data));
    ASSERT_TRUE(asset);
    ibvr_proxy_mesh mesh{};
    ASSERT_EQ(ibvr_asset_get_proxy(asset.get(), &mesh), IBVR_SUCCESS);
    ASSERT_EQ(mesh.vertex_count, data.proxy.vertexCount());
    ASSERT_EQ(mesh.triangle_count, data.proxy.triangleCount());
    EXPECT_EQ(std::memcmp(mesh.positions, data.proxy.positions.data(), data.proxy.positions.size() * sizeof(float)), 0);
    EXPECT_EQ(std::memcmp(mesh.indices, data.proxy.indices.data(), data.proxy.indices.size() * sizeof(uint32_t)), 0);
    EXPECT_EQ(ibvr_asset_get_proxy(asset.get(), nullptr), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(ibvr_asset_get_proxy(nullptr, &mesh), IBVR_ERROR_INVALID_ARGUMENT);
    ibvr::Asset wrapped;
    const std::vector<uint8_t> bytes = encode(data);
    ASSERT_EQ(ibvr::Asset::openMemory(bytes.data(), bytes.size(), "quad.olf", &wrapped), IBVR_SUCCESS);
    ibvr_proxy_mesh wrapped_mesh{};
    ASSERT_EQ(wrapped.proxy(&wrapped_mesh), IBVR_SUCCESS);
    EXPECT_EQ(wrapped_mesh.triangle_count, mesh.triangle_count);
}

TEST(AssetApi, StructSizeNamesTheLayout) {
    const auto bytes = smallAssetBytes();
    ibvr_asset_open_info info{};
    ibvr_asset* asset = nullptr;
    ibvr_error err{};
    info.struct_size = sizeof info + 8;  // a header newer than the library
    EXPECT_EQ(ibvr_asset_open_memory(bytes.data(), bytes.size(), "a.olf", &info, &asset, &err),
              IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(asset, nullptr);
    EXPECT_NE(std::string(err.message).find("struct_size"), std::string::npos) << err.message;
    info.struct_size = 4;  // no layout is that small
    EXPECT_EQ(ibvr_asset_open_memory(bytes.data(), bytes.size(), "a.olf", &info, &asset, &err),
              IBVR_ERROR_INVALID_ARGUMENT);
    info.struct_size = sizeof info;
    ASSERT_EQ(ibvr_asset_open_memory(bytes.data(), bytes.size(), "a.olf", &info, &asset, &err), IBVR_SUCCESS)
        << err.message;
    AssetPtr owned(asset);

    ibvr_asset_info out{};
    out.struct_size = sizeof out;
    ASSERT_EQ(ibvr_asset_get_info(asset, &out), IBVR_SUCCESS);
    EXPECT_EQ(out.struct_size, sizeof out);  // the caller's value stays
    EXPECT_EQ(out.view_count, 2u);
    ibvr_asset_info untouched{};
    untouched.struct_size = sizeof untouched + 4;
    EXPECT_EQ(ibvr_asset_get_info(asset, &untouched), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(untouched.view_count, 0u);  // left unchanged on failure

    ibvr_renderer_create_info ri{};
    ri.struct_size = 1;
    ibvr_renderer* r = reinterpret_cast<ibvr_renderer*>(&ri);
    EXPECT_EQ(ibvr_renderer_create(asset, &ri, &r, &err), IBVR_ERROR_INVALID_ARGUMENT);  // refused before GL
    EXPECT_EQ(r, nullptr);
    EXPECT_NE(std::string(err.message).find("struct_size 1"), std::string::npos) << err.message;
}

TEST(AssetApi, DocumentedFailuresLeaveOutputsUnchanged) {
    AssetPtr asset = openAsset(smallAssetBytes());
    ASSERT_TRUE(asset);
    ibvr_camera cam{};
    cam.width = 77;
    EXPECT_EQ(ibvr_asset_get_camera(asset.get(), 2, &cam), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(cam.width, 77u);
    EXPECT_EQ(ibvr_asset_get_camera(nullptr, 0, &cam), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(ibvr_asset_get_camera(asset.get(), 0, nullptr), IBVR_ERROR_INVALID_ARGUMENT);
    ibvr_camera degenerate = makeIbvrCameraAt(0, 0, 5);
    degenerate.at[2] = 5;  // eye == at
    double n = -1, f = -1;
    EXPECT_EQ(ibvr_asset_depth_range(asset.get(), &degenerate, &n, &f), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(n, -1.0);
    EXPECT_EQ(f, -1.0);
    ibvr_camera behind = makeIbvrCameraAt(0, 0, 5);
    behind.at[2] = 10;  // looking away from the quad
    ASSERT_EQ(ibvr_asset_depth_range(asset.get(), &behind, &n, &f), IBVR_SUCCESS);
    EXPECT_DOUBLE_EQ(f, 1.0);
    EXPECT_DOUBLE_EQ(n, 1e-4);
    EXPECT_EQ(ibvr_asset_depth_range(asset.get(), nullptr, &n, &f), IBVR_ERROR_INVALID_ARGUMENT);
}

TEST(AssetApi, FailingAllocatorIsOutOfMemory) {
    ibvr_asset_open_info info{};
    info.allocator = {[](void*, size_t, size_t) -> void* { return nullptr; }, [](void*, void*) {}, nullptr};
    const auto bytes = smallAssetBytes();
    ibvr_asset* asset = nullptr;
    ibvr_error err{};
    EXPECT_EQ(ibvr_asset_open_memory(bytes.data(), bytes.size(), "a", &info, &asset, &err), IBVR_ERROR_OUT_OF_MEMORY);
    EXPECT_EQ(asset, nullptr);
}

TEST(AssetApi, VersionAndResultStrings) {
    EXPECT_EQ(ibvr_version(), IBVR_VERSION);
    EXPECT_EQ(IBVR_VERSION_GET_MAJOR(ibvr_version()), uint32_t(IBVR_VERSION_MAJOR));
    EXPECT_EQ(IBVR_VERSION_GET_MINOR(ibvr_version()), uint32_t(IBVR_VERSION_MINOR));
    char expect[32];
    std::snprintf(expect, sizeof expect, "%d.%d.%d", IBVR_VERSION_MAJOR, IBVR_VERSION_MINOR, IBVR_VERSION_PATCH);
    EXPECT_STREQ(ibvr_version_string(), expect);
    EXPECT_STREQ(ibvr_result_string(IBVR_SUCCESS), "success");
    EXPECT_STREQ(ibvr_result_string(IBVR_ERROR_INVALID_ASSET), "invalid asset");
    EXPECT_STREQ(ibvr_result_string(IBVR_ERROR_NOT_LOADED), "not loaded yet");
    // Every value of the enum's range (0..7: 3 bits) is an enumerator now; a value past it would be
    // undefined behaviour in C++ itself (UBSan's -fsanitize=enum reports it), so "unknown result"
    // is what a C host passing a stray int gets, untested here.
}

TEST(AssetApi, CppWrapperIsMoveOnlyAndReportsErrors) {
    static_assert(!std::is_copy_constructible_v<ibvr::Asset>);
    static_assert(std::is_nothrow_move_constructible_v<ibvr::Asset>);
    static_assert(!std::is_copy_constructible_v<ibvr::Renderer>);
    const auto bytes = smallAssetBytes();
    ibvr::Asset a;
    std::string message;
    ASSERT_EQ(ibvr::Asset::openMemory(bytes.data(), bytes.size(), "w.olf", &a, &message), IBVR_SUCCESS) << message;
    EXPECT_TRUE(a);
    ibvr_asset_info ai{};
    ASSERT_EQ(a.info(&ai), IBVR_SUCCESS);
    EXPECT_EQ(ai.view_count, 2u);
    ibvr_camera c{};
    ASSERT_EQ(a.camera(1, &c), IBVR_SUCCESS);
    EXPECT_EQ(a.camera(2, &c), IBVR_ERROR_INVALID_ARGUMENT);  // no longer a silent zero camera
    double n = 0, f = 0;
    EXPECT_EQ(a.depthRange(c, &n, &f), IBVR_SUCCESS);
    EXPECT_GT(f, n);
    EXPECT_EQ(ibvr::version(), ibvr_version());
    float view[16], proj[16];
    EXPECT_EQ(ibvr::cameraMatrices(c, n, f, view, proj), IBVR_SUCCESS);
    ibvr::Asset b = std::move(a);
    EXPECT_FALSE(a);
    EXPECT_TRUE(b);
    EXPECT_EQ(ibvr::Asset::openFile("/nonexistent.olf", &a, &message), IBVR_ERROR_IO);
    EXPECT_NE(message.find("/nonexistent.olf"), std::string::npos);
    // Streaming: the prefix, an open from a source, the key views' ranges.
    uint64_t need = 0;
    EXPECT_EQ(ibvr::Asset::openPrefix(bytes.data(), 64, &need, &message), IBVR_SUCCESS) << message;
    EXPECT_GT(need, 64u);
    EXPECT_EQ(ibvr::Asset::openPrefix("not an asset, just text for the wrapper's message ......", 64, &need, &message),
              IBVR_ERROR_INVALID_ASSET);
    EXPECT_NE(message.find("identifier"), std::string::npos) << message;
    ibvr_asset_source src{};
    src.read = [](void* user, uint64_t offset, size_t size, void* dst) {
        std::memcpy(dst, static_cast<const uint8_t*>(user) + offset, size);
        return IBVR_READ_OK;
    };
    src.user = const_cast<uint8_t*>(bytes.data());
    src.size = bytes.size();
    ibvr::Asset streamed;
    ASSERT_EQ(ibvr::Asset::openSource(src, "s.olf", &streamed, &message), IBVR_SUCCESS) << message;
    uint64_t off = 0, size = 0;
    EXPECT_EQ(streamed.keyViewRange(1, &off, &size), IBVR_SUCCESS);
    EXPECT_GT(size, 0u);
    EXPECT_EQ(streamed.keyViewRange(2, &off, &size), IBVR_ERROR_INVALID_ARGUMENT);
    src.read = nullptr;
    EXPECT_EQ(ibvr::Asset::openSource(src, "s.olf", &streamed, &message), IBVR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(message.find("s.olf"), std::string::npos) << message;
}

}  // namespace
