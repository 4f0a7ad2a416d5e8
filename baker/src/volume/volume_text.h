// baker/src/volume/volume_text.h: the baker's readers parse text with formats' strict helpers
// (ibvr/formats/text_parse.h); this brings them into ibvr::baker::detail, where the readers live.
#pragma once

#include <ibvr/formats/text_parse.h>

namespace ibvr::baker::detail {
using namespace ibvr::formats::text;
}  // namespace ibvr::baker::detail
