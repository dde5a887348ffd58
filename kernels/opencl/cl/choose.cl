/* Minimum-energy ok solution per problem: a device reduction by atomics (ties: lowest index). */
#include "dlac.h"
#pragma OPENCL EXTENSION cl_khr_int64_extended_atomics : enable

/* real -> unsigned key with the same order (finite values and infinities) */
inline ulong order_key(real e) {
#ifdef DLAC_FP64
    ulong u = as_ulong(e);
#else
    ulong u = (ulong)as_uint(e) << 32;
#endif
    return (u >> 63) ? ~u : (u | 0x8000000000000000UL);
}

__kernel void choose_min(__global const int *problem, __global const real *energy,
                         __global const int *status, __global ulong *best) {
    size_t i = get_global_id(0);
    if (status[i] == ST_OK) atom_min(best + problem[i], order_key(energy[i]));
}

__kernel void choose_index(__global const int *problem, __global const real *energy,
                           __global const int *status, __global const ulong *best, __global int *choice) {
    size_t i = get_global_id(0);
    real e = energy[i];
    if (status[i] == ST_OK && isfinite(e) && order_key(e) == best[problem[i]])
        atomic_min(choice + problem[i], (int)i);
}
