// Process start-up: glibc's malloc asked for transparent huge pages.
#pragma once

namespace bbw::cli {

// glibc maps each large block afresh (CHOLMOD allocates and frees a factor of 10-100 MB
// per active-set iteration) and the kernel faults it in 4 KiB at a time: on the armadillo
// that was 58 s of system time in a 111 s solve. glibc's tunable glibc.malloc.hugetlb=1
// asks for transparent huge pages on those blocks (2 MiB, 512x fewer faults), but glibc
// reads its tunables only when a process starts, so this runs bbw again, once, with it
// added to GLIBC_TUNABLES. It returns (doing nothing) when GLIBC_TUNABLES already names
// glibc.malloc.hugetlb (so `GLIBC_TUNABLES=glibc.malloc.hugetlb=0` opts out), when the
// kernel has transparent huge pages off, after the restart, or when the restart fails.
void restart_with_huge_pages(char** argv);

// Whether this process runs with glibc.malloc.hugetlb=1 (reported by `bbw bench`).
bool malloc_uses_huge_pages();

}  // namespace bbw::cli
