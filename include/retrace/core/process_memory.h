#pragma once

namespace retrace {

// Peak resident memory of this process in MB (VmHWM of /proc/self/status;
// unlike getrusage it starts afresh at exec), or -1 where unavailable.
// Memory targets are reported with it (`retrace bench repeat`).
double PeakResidentMb();

}  // namespace retrace
