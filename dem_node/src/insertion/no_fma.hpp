// Same bits on every machine: a fused multiply-add (which GCC forms by default wherever the target
// has one, e.g. on aarch64) rounds differently from a multiply then an add, and would move random
// positions and accept/reject decisions between platforms. Every .cpp file of insertion/ includes
// this header last: contraction is then off for that file's functions and for the header
// functions inlined into them. (qs_dem is compiled with -ffp-contract=off as well; this keeps
// insertion's promise for a file built with other flags.)
#pragma once

#if defined(__clang__)
#pragma clang fp contract(off)
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif
