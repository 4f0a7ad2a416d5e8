// ibvr/formats/row_filter.h: the row filter of key views and ray slices (formats/SPEC.md §7): PNG's
// five filter types on 4-byte pixels, one type byte per row.
#pragma once

#include <cstdint>
#include <vector>

namespace ibvr::formats {

// Filtered size of an image w x h: h * (1 + 4 w).
inline uint64_t filteredSize(uint64_t w, uint64_t h) { return h * (1 + 4 * w); }
// How the writer picks each row's filter type (both deterministic):
//  - MinAbsResidual: the minimum sum of absolute signed residuals (ties: lowest type), PNG's heuristic.
//  - None: type 0 on every row. Key views use it: zstd finds the repeats in their raw pixels that the
//    residuals hide, so they come out smaller than with MinAbsResidual (docs/benchmarks.md).
enum class RowFilterChoice { MinAbsResidual, None };
// Appends the filtered rows of `rgba` (w*h*4 bytes) to `out`.
void filterRows(const uint8_t* rgba, uint32_t w, uint32_t h, std::vector<uint8_t>* out,
                RowFilterChoice choice = RowFilterChoice::MinAbsResidual);
// Reverses filterRows from `in` (exactly filteredSize(w, h) bytes) into `rgba` (w*h*4 bytes).
// Returns false, with the bad row in *bad_row, when a row's filter type is not 0..4.
bool unfilterRows(const uint8_t* in, uint32_t w, uint32_t h, uint8_t* rgba, uint32_t* bad_row);

}  // namespace ibvr::formats
