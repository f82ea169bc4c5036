#pragma once
// One fuzz input through the host's decoding path: the bytes are cut into frames (1 byte
// flags, 2 bytes id, 1 byte length, then the payload) and fed to a CanDecoder; the same bytes
// are also parsed as candump lines and as kernel wire frames. Shared by the libFuzzer target
// (can_decoder_fuzz.cpp), its seed maker (make_seeds.cpp) and the bounded run in
// tests/unit/can_fuzz_test.cpp.
#include <cstddef>
#include <cstdint>

#include "firmware_bridge/core/can_frame.h"

namespace echosight::can {
// Returns the number of inputs that decoded into an event (so the work is not optimised away),
// or -1 when the decoder let through a pose that breaks the DBC: a position outside [-4, 4] m,
// a non-finite value or an orientation that is not a unit quaternion. The fuzz target traps on
// -1, so the fuzzer searches for invalid poses as well as for crashes and UB.
int can_fuzz_one(const std::uint8_t* data, std::size_t size) noexcept;

// The inverse of the frame cutting above: appends f to out[*used, cap) in the input layout
// (the flags' two steering bits cleared, the id's low 16 bits). False when it does not fit.
bool can_fuzz_append(const CanFrame& f, std::uint8_t* out, std::size_t cap,
                     std::size_t* used) noexcept;
}  // namespace echosight::can
