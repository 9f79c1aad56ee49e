// Background threads yield the cores to the missions' own, and every thread says what it is.
#pragma once

namespace pipeslam {

// Lowers the calling thread's scheduling priority (its nice value, raised by `steps`; Linux
// schedules threads one by one). For work that nothing waits on while a mission runs, such as
// the LiDAR-only ICP peer: on two cores, three busy threads take turns, and an online window
// solve would otherwise wait for its core. Not for work a mission waits on (the OctoMap, made
// in the map's rebuild). Best effort: a failure leaves the priority as it was.
void LowerThisThreadsPriority(int steps);

// Names the calling thread (at most 15 characters kept): `perf report --sort comm`, top -H and
// gdb then tell the missions, the ICP peer and the map's workers apart. Best effort.
void NameThisThread(const char* name);

// The steps for background work: CFS then weighs such a thread at about a tenth of a normal one.
inline constexpr int kBackgroundNice = 10;
// For a comparison that runs beside the product's own work and is waited for (the baseline
// mission beside the cooperative one): about a third of a normal thread's weight.
inline constexpr int kComparisonNice = 5;
// For a comparison's work that waits for the product's own anyway (the baseline's mission-end
// smoothing, whose map is built after the cooperative mission's): about a sixth.
inline constexpr int kWaitingComparisonNice = 8;

}  // namespace pipeslam
