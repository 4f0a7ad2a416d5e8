// ibvr/formats/view_box.h: the axis-aligned box that view sets frame (the volume's box, world units).
#pragma once

namespace ibvr::formats {

struct ViewBox {
    double lo[3] = {0, 0, 0};
    double hi[3] = {0, 0, 0};
};

}  // namespace ibvr::formats
