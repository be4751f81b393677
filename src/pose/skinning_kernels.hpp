// Private: the choice between the skinning kernels of src/pose/skinning.cpp, so that tests can
// run each of them on a machine that has both.
#pragma once

#include "bbw/skinning.hpp"

namespace bbw::detail {

enum class SkinKernel {
  automatic,  // for float the best of AVX-512, AVX2 + FMA the CPU has, else portable
  portable,   // GCC/Clang vector extensions, any CPU, float and double
  avx2,       // x86-64 AVX2 + FMA, float only (double takes the portable kernel)
  avx512,     // x86-64 AVX-512F (with AVX2 + FMA) LBS, DQS as avx2; float only (double:
              // portable)
};

// Whether this build has the AVX2 kernels and the CPU running it has AVX2 and FMA.
bool skin_avx2_available();
// Whether this build has the AVX-512 kernels and the CPU has AVX-512F, AVX2 and FMA.
bool skin_avx512_available();

// lbs / dqs on fixed influences with the given kernel; the public lbs / dqs use automatic.
// Throws InvalidInput for SkinKernel::avx2 (avx512) when skin_avx2_available()
// (skin_avx512_available()) is false.
template <class Scalar>
void skin_fixed_with(SkinKernel kernel, bool dual, const PointsT<Scalar>& V,
                     const FixedInfluences<Scalar>& I, const Pose& T, PointsT<Scalar>& U,
                     int threads);

// stream_baseline with the given kernel: AVX2 (float, k = 4, 3D; else portable; avx512 and
// automatic take it too, there is no AVX-512 baseline) or the portable loop. The public
// stream_baseline uses automatic. Throws InvalidInput for a kernel the CPU lacks.
template <class Scalar>
void stream_baseline_with(SkinKernel kernel, const PointsT<Scalar>& V,
                          const FixedInfluences<Scalar>& I, PointsT<Scalar>& U, int threads);

}  // namespace bbw::detail
