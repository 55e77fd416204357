// Compiled as C++17 (CMakeLists.txt): the headers the ROS adapter includes
// must stay valid C++17.
#include "retrace/navigator/frame_normalizer.h"
#include "retrace/navigator/navigator.h"
#include "retrace/navigator/velocity_loop.h"

static_assert(__cplusplus == 201703L, "this file checks the C++17 headers as C++17");
