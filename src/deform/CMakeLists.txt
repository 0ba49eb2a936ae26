surfwrap_layer(surfwrap_deform PUBLIC_LIBS surfwrap_core PRIVATE_LIBS TBB::tbb)
# Every SIMD width of the step must round like the per-vertex code: no multiply and add
# contracted into one fused multiply-add (GCC does that by default where the target has FMA,
# as the AVX-512 lanes' target does).
target_compile_options(surfwrap_deform PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
