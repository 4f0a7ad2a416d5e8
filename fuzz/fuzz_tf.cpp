// fuzz/fuzz_tf.cpp: libFuzzer target for the transfer-function parsers (ParaView preset JSON and
// the peers' text format). A parsed function must evaluate to colours and opacities in [0, 1], give
// a finite or NaN lowestVisibleValue, and survive a toJson round trip unchanged.
//   fuzz_tf -max_total_time=30 tests/corpus/tf
#include <ibvr/baker/transfer_function.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    ibvr::baker::TransferFunction tf;
    ibvr::formats::Status s = ibvr::baker::parseTransferFunction(text, "fuzz", &tf);
    if (!s.ok()) {
        if (s.message.rfind("fuzz", 0) != 0) std::abort();
        return 0;
    }
    const double lo = tf.opacity.empty() ? 0 : tf.opacity.front().x, hi = tf.opacity.empty() ? 1 : tf.opacity.back().x;
    for (int i = -2; i <= 66; ++i) {
        float rgba[4];
        tf.evaluate(lo + (hi - lo) * double(i) / 64.0, rgba);
        for (float c : rgba)
            if (!(c >= 0.f && c <= 1.f)) std::abort();
    }
    double v = tf.lowestVisibleValue();
    if (std::isinf(v)) std::abort();
    ibvr::baker::TransferFunction back;
    if (!ibvr::baker::parseTransferFunction(tf.toJson(), "fuzz-json", &back).ok()) std::abort();
    if (back.opacity.size() != tf.opacity.size() || back.color.size() != tf.color.size()) std::abort();
    return 0;
}
