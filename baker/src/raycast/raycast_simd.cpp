// baker/src/raycast/raycast_simd.cpp: see raycast_simd.h. Compiled once per Highway target
// (foreach_target.h re-includes this file); the dispatch picks the best the CPU has at the first
// call. Each vector operation below is, lane by lane, the scalar operation of raycast_kernel.h.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "raycast/raycast_simd.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>

#include <algorithm>
#include <cstring>
#include <type_traits>

#include "raycast/raycast_bricks.h"
#include "raycast/raycast_kernel.h"
#include "raycast/raycast_simd.h"

HWY_BEFORE_NAMESPACE();
namespace ibvr::baker::detail {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using DF = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<DF>;
using DU = hn::RebindToUnsigned<DF>;
using VF = hn::Vec<DF>;
using VI = hn::Vec<DI>;

constexpr int kY = kBrickNodes, kZ = kBrickNodes * kBrickNodes;  // node strides
// Whole vectors are processed: up to a vector's lanes past the chunk (64 covers 2048-bit vectors).
constexpr int kMaxLanes = 64;
static_assert(HWY_MAX_BYTES / sizeof(float) <= kMaxLanes);
constexpr int kSpan = kRunChunk + kMaxLanes;

HWY_INLINE VF lerp(VF a, VF b, VF f) { return hn::Add(a, hn::Mul(f, hn::Sub(b, a))); }  // a + f (b - a)

// int(x) clamped to [0, hi], and the fraction x - float(i) (the kernel's cell arithmetic).
HWY_INLINE VI cell(DF df, DI di, VF x, int hi, VF* frac) {
    const VI i = hn::Max(hn::Zero(di), hn::Min(hn::ConvertTo(di, x), hn::Set(di, hi)));
    *frac = hn::Sub(x, hn::ConvertTo(df, i));
    return i;
}

// Integer nodes (uint8 or uint16): one load per row of a node and its +x neighbour (16 or 32
// bits; the node in the low half: little endian), zero-extended into the lanes, for all `count`
// lanes of the chunk: those past its m samples hold nodes inside the grid's bricks too (the clamps)
// and are computed but never used. (Zeroing them instead cost four memset calls a chunk.)
// Lane q reads brick brick0 + rel[q] bricks, node node[q].
template <typename T>
HWY_INLINE void loadCorners(const T* brick0, const int32_t* rel, const int32_t* node, int count, uint32_t (*w)[kSpan]) {
    static_assert(sizeof(T) <= 2);
    using Pair = std::conditional_t<sizeof(T) == 1, uint16_t, uint32_t>;
    auto pair = [](const T* c) {
        Pair v;
        std::memcpy(&v, c, sizeof v);
        return uint32_t(v);
    };
    for (int q = 0; q < count; ++q) {
        const T* c = brick0 + int64_t(rel[q]) * int64_t(kBrickStride<T>) + node[q];
        w[0][q] = pair(c);
        w[1][q] = pair(c + kY);
        w[2][q] = pair(c + kZ);
        w[3][q] = pair(c + kZ + kY);
    }
}

// A row's node (low `kBits` of each lane) and its +x neighbour (the next `kBits`), lerped by fx.
template <int kBits>
HWY_INLINE VF rowLerp(const uint32_t* w, VF fx) {
    const DF df;
    const DI di;
    const DU du;
    const auto v = hn::Load(du, w);
    const VF lo = hn::ConvertTo(df, hn::BitCast(di, hn::And(v, hn::Set(du, (1u << kBits) - 1u))));
    const VF hi = hn::ConvertTo(df, hn::BitCast(di, hn::ShiftRight<kBits>(v)));
    return lerp(lo, hi, fx);
}

// The block's samples [i0, i0 + m) (i = j - block, frame f): table entry offsets (in floats) and
// fractions, for whole vectors (lanes past m hold valid, unused values).
template <typename T>
HWY_INLINE void classifyChunk(const T* storage, const RunParams& p, const SampleFrame& f, int i0, int m, int32_t* entry,
                              float* frac) {
    const DF df;
    const DI di;
    const int n = int(hn::Lanes(df));
    const int count = (m + n - 1) / n * n;
    HWY_ALIGN int32_t node[kSpan], rel[kSpan];
    HWY_ALIGN float fxs[kSpan], fys[kSpan], fzs[kSpan];
    const VF eighth = hn::Set(df, 0.125f);
    const VI zero = hn::Zero(di);
    // samplePosition() per axis: the float position, its brick (clamped into the grid) relative
    // to the frame's, and the brick-local coordinate.
    auto axis = [&](VF fi, int a, VI* rel_b) {
        const VF x = hn::Add(hn::Set(df, f.l[a]), hn::Mul(fi, hn::Set(df, p.d[a])));
        const VI fb = hn::Set(di, f.b[a]);
        const VI b = hn::Max(
            zero, hn::Min(hn::Add(hn::ConvertTo(di, hn::Floor(hn::Mul(x, eighth))), fb), hn::Set(di, p.bricks[a] - 1)));
        *rel_b = hn::Sub(b, fb);
        return hn::Sub(x, hn::ConvertTo(df, hn::ShiftLeft<3>(*rel_b)));
    };
    const VI nbx = hn::Set(di, p.bricks[0]), nby = hn::Set(di, p.bricks[1]);
    for (int q = 0; q < count; q += n) {
        const VF fi = hn::Iota(df, float(i0 + q));  // exact: small integers
        VI rx, ry, rz;
        const VF x = axis(fi, 0, &rx), y = axis(fi, 1, &ry), z = axis(fi, 2, &rz);
        VF fx, fy, fz;
        const VI ix = cell(df, di, x, kBrickCells - 1, &fx);
        const VI iy = cell(df, di, y, kBrickCells - 1, &fy);
        const VI iz = cell(df, di, z, kBrickCells - 1, &fz);
        const VI y9 = hn::Add(hn::ShiftLeft<3>(iy), iy);  // 9 iy and 81 iz by shifts (every target has them)
        const VI z81 = hn::Add(hn::Add(hn::ShiftLeft<6>(iz), hn::ShiftLeft<4>(iz)), iz);
        hn::Store(hn::Add(ix, hn::Add(y9, z81)), di, node + q);
        hn::Store(hn::Add(rx, hn::Mul(nbx, hn::Add(ry, hn::Mul(nby, rz)))), di, rel + q);
        hn::Store(fx, df, fxs + q);
        hn::Store(fy, df, fys + q);
        hn::Store(fz, df, fzs + q);
    }
    const T* brick0 =
        storage + int64_t((int64_t(f.b[2]) * p.bricks[1] + f.b[1]) * p.bricks[0] + f.b[0]) * int64_t(kBrickStride<T>);
    const VF scale = hn::Set(df, p.scale);
    auto finish = [&](int q, VF c00, VF c10, VF c01, VF c11) {
        const VF fy = hn::Load(df, fys + q), fz = hn::Load(df, fzs + q);
        const VF c0 = lerp(c00, c10, fy);
        const VF c1 = lerp(c01, c11, fy);
        const VF u = hn::Mul(scale, lerp(c0, c1, fz));
        VF fr;
        hn::Store(hn::ShiftLeft<3>(cell(df, di, u, p.last_index, &fr)), di, entry + q);  // 8 floats an entry
        hn::Store(fr, df, frac + q);
    };
    if constexpr (sizeof(T) <= 2) {
        constexpr int kBits = 8 * int(sizeof(T));
        HWY_ALIGN uint32_t w[4][kSpan];
        loadCorners(brick0, rel, node, count, w);
        for (int q = 0; q < count; q += n) {
            const VF fx = hn::Load(df, fxs + q);
            finish(q, rowLerp<kBits>(w[0] + q, fx), rowLerp<kBits>(w[1] + q, fx), rowLerp<kBits>(w[2] + q, fx),
                   rowLerp<kBits>(w[3] + q, fx));
        }
    } else {
        HWY_ALIGN float lo[4][kSpan], hi[4][kSpan];
        for (int q = 0; q < count; ++q) {
            const T* c = brick0 + int64_t(rel[q]) * int64_t(kBrickStride<T>) + node[q];
            const int off[4] = {0, kY, kZ, kZ + kY};
            for (int k = 0; k < 4; ++k) lo[k][q] = c[off[k]], hi[k][q] = c[off[k] + 1];
        }
        for (int q = 0; q < count; q += n) {
            const VF fx = hn::Load(df, fxs + q);
            auto row = [&](int k) { return lerp(hn::Load(df, lo[k] + q), hn::Load(df, hi[k] + q), fx); };
            finish(q, row(0), row(1), row(2), row(3));
        }
    }
}

// Both entries transparent (premultiplied: all eight floats zero): the sample changes nothing;
// compared as bits (either zero's sign), one test and one branch.
HWY_INLINE bool transparentPair(const float* e) {
    uint32_t a0, a1;
    std::memcpy(&a0, e + 3, 4);
    std::memcpy(&a1, e + 7, 4);
    return ((a0 | a1) << 1) == 0;
}

// What the serial step composites into: (r, g, b) and the transmittance. over() adds one
// sample (its two table entries e and the fraction f: classify() and the compositing of
// raycast.cpp, channel by channel) and says whether the transmittance fell below eps.
#if HWY_TARGET == HWY_SCALAR
struct Accumulator {
    float c0, c1, c2, tr;
    explicit Accumulator(const float* acc) : c0(acc[0]), c1(acc[1]), c2(acc[2]), tr(acc[3]) {}
    HWY_INLINE bool over(const float* e, float f, float eps) {
        c0 += tr * (e[0] + f * e[4]);
        c1 += tr * (e[1] + f * e[5]);
        c2 += tr * (e[2] + f * e[6]);
        tr *= 1.0f - (e[3] + f * e[7]);
        return tr < eps;
    }
    void store(float* acc) const { acc[0] = c0, acc[1] = c1, acc[2] = c2, acc[3] = tr; }
};
#else
// One sample's four channels at once (lanes r, g, b, a), the transmittance broadcast in every
// lane: lane by lane the scalar version's operations. (Scalar code kept the four floats in one
// register and shuffled them around every sample, doubling the transmittance's dependency chain.)
struct Accumulator {
    using D4 = hn::Full128<float>;
    hn::Vec<D4> c, tr;  // c: lanes 0-2 colour, lane 3 accumulates unused values
    explicit Accumulator(const float* acc) : c(hn::LoadU(D4(), acc)), tr(hn::Set(D4(), acc[3])) {}
    HWY_INLINE bool over(const float* e, float f, float eps) {
        const D4 d4;
        const auto s = hn::Add(hn::LoadU(d4, e), hn::Mul(hn::Set(d4, f), hn::LoadU(d4, e + 4)));
        c = hn::Add(c, hn::Mul(tr, s));
        tr = hn::Mul(tr, hn::Sub(hn::Set(d4, 1.0f), hn::Broadcast<3>(s)));
        return hn::GetLane(tr) < eps;
    }
    void store(float* acc) const {
        const float t = hn::GetLane(tr);
        hn::StoreU(c, D4(), acc);
        acc[3] = t;
    }
};
#endif

// The serial step of a chunk: samples q < m in order, behind acc = (r, g, b, transmittance).
// Returns how many it took (m, or fewer when the transmittance fell below eps: *stop).
HWY_INLINE int compositeChunk(const float* table, const int32_t* entry, const float* frac, int m, float eps, float* acc,
                              bool* stop) {
    Accumulator a(acc);
    int q = 0;
    while (q < m) {
        const float* e = table + entry[q];
        const float f = frac[q];
        ++q;
        if (transparentPair(e)) continue;
        if (a.over(e, f, eps)) {
            *stop = true;
            break;
        }
    }
    a.store(acc);
    return q;
}

template <typename T>
int CompositeRunImpl(const RunParams& p, const T* storage, int64_t j, int n, float* acc) {
    HWY_ALIGN int32_t entry[kSpan];
    HWY_ALIGN float frac[kSpan];
    int i = 0;
    bool stop = false;
    int64_t frame_block = -1;
    SampleFrame f{};
    while (i < n && !stop) {
        // The samples of one block (kFrameBlock-aligned lattice indices) share its frame.
        const int64_t at = j + i;
        const int64_t block = at - at % kFrameBlock;
        if (block != frame_block) f = sampleFrame(p, block), frame_block = block;
        const int i0 = int(at - block);
        const int m = std::min(std::min(n - i, kRunChunk), kFrameBlock - i0);
        classifyChunk(storage, p, f, i0, m, entry, frac);
        i += compositeChunk(p.table, entry, frac, m, p.eps, acc, &stop);
    }
    return i;
}

// CompositeRunImpl across cuts: each chunk is classified once, and its serial step runs in parts,
// one per segment it crosses. The chunk loop is CompositeRunImpl's, written out again: shared
// through a lambda, truth renders (which only CompositeRunImpl serves) took 4 % longer
// (docs/benchmarks.md, "Faster slices").
template <typename T>
int CompositeRunCutImpl(const RunParams& p, const T* storage, int64_t j, int n, const int64_t* cuts, size_t* cur,
                        Accum* accs) {
    HWY_ALIGN int32_t entry[kSpan];
    HWY_ALIGN float frac[kSpan];
    size_t k = *cur;
    while (cuts[k + 1] <= j) ++k;
    float acc[4] = {accs[k].c[0], accs[k].c[1], accs[k].c[2], accs[k].t};
    int i = 0;
    bool stop = false;
    int64_t frame_block = -1;
    SampleFrame f{};
    while (i < n && !stop) {
        const int64_t at = j + i;
        const int64_t block = at - at % kFrameBlock;
        if (block != frame_block) f = sampleFrame(p, block), frame_block = block;
        const int i0 = int(at - block);
        const int m = std::min(std::min(n - i, kRunChunk), kFrameBlock - i0);
        classifyChunk(storage, p, f, i0, m, entry, frac);
        int q = 0;
        while (q < m && !stop) {
            if (cuts[k + 1] <= at + q) {  // the next segment starts here (empty ones are passed)
                accs[k] = Accum{{acc[0], acc[1], acc[2]}, acc[3]};
                while (cuts[k + 1] <= at + q) ++k;
                acc[0] = accs[k].c[0], acc[1] = accs[k].c[1], acc[2] = accs[k].c[2], acc[3] = accs[k].t;
            }
            const int part = int(std::min<int64_t>(m - q, cuts[k + 1] - (at + q)));
            q += compositeChunk(p.table, entry + q, frac + q, part, p.eps, acc, &stop);
        }
        i += q;
    }
    accs[k] = Accum{{acc[0], acc[1], acc[2]}, acc[3]};
    *cur = k;
    return i;
}

int CompositeRunCut8(const RunParams& p, const uint8_t* storage, int64_t j, int n, const int64_t* cuts, size_t* cur,
                     Accum* accs) {
    return CompositeRunCutImpl(p, storage, j, n, cuts, cur, accs);
}
int CompositeRunCut16(const RunParams& p, const uint16_t* storage, int64_t j, int n, const int64_t* cuts, size_t* cur,
                      Accum* accs) {
    return CompositeRunCutImpl(p, storage, j, n, cuts, cur, accs);
}
int CompositeRunCut32(const RunParams& p, const float* storage, int64_t j, int n, const int64_t* cuts, size_t* cur,
                      Accum* accs) {
    return CompositeRunCutImpl(p, storage, j, n, cuts, cur, accs);
}

int CompositeRun8(const RunParams& p, const uint8_t* storage, int64_t j, int n, float* acc) {
    return CompositeRunImpl(p, storage, j, n, acc);
}
int CompositeRun16(const RunParams& p, const uint16_t* storage, int64_t j, int n, float* acc) {
    return CompositeRunImpl(p, storage, j, n, acc);
}
int CompositeRun32(const RunParams& p, const float* storage, int64_t j, int n, float* acc) {
    return CompositeRunImpl(p, storage, j, n, acc);
}
int64_t Target() { return HWY_TARGET; }

}  // namespace HWY_NAMESPACE
}  // namespace ibvr::baker::detail
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace ibvr::baker::detail {

HWY_EXPORT(CompositeRun8);
HWY_EXPORT(CompositeRun16);
HWY_EXPORT(CompositeRun32);
HWY_EXPORT(CompositeRunCut8);
HWY_EXPORT(CompositeRunCut16);
HWY_EXPORT(CompositeRunCut32);
HWY_EXPORT(Target);

int compositeRun(const RunParams& p, const uint8_t* storage, int64_t j, int n, float acc[4]) {
    return HWY_DYNAMIC_DISPATCH(CompositeRun8)(p, storage, j, n, acc);
}
int compositeRun(const RunParams& p, const uint16_t* storage, int64_t j, int n, float acc[4]) {
    return HWY_DYNAMIC_DISPATCH(CompositeRun16)(p, storage, j, n, acc);
}
int compositeRun(const RunParams& p, const float* storage, int64_t j, int n, float acc[4]) {
    return HWY_DYNAMIC_DISPATCH(CompositeRun32)(p, storage, j, n, acc);
}
int compositeRunCut(const RunParams& p, const uint8_t* storage, int64_t j, int n, const int64_t* cuts, size_t* cur,
                    Accum* accs) {
    return HWY_DYNAMIC_DISPATCH(CompositeRunCut8)(p, storage, j, n, cuts, cur, accs);
}
int compositeRunCut(const RunParams& p, const uint16_t* storage, int64_t j, int n, const int64_t* cuts, size_t* cur,
                    Accum* accs) {
    return HWY_DYNAMIC_DISPATCH(CompositeRunCut16)(p, storage, j, n, cuts, cur, accs);
}
int compositeRunCut(const RunParams& p, const float* storage, int64_t j, int n, const int64_t* cuts, size_t* cur,
                    Accum* accs) {
    return HWY_DYNAMIC_DISPATCH(CompositeRunCut32)(p, storage, j, n, cuts, cur, accs);
}
const char* compositeRunTarget() { return hwy::TargetName(HWY_DYNAMIC_DISPATCH(Target)()); }

}  // namespace ibvr::baker::detail
#endif  // HWY_ONCE
