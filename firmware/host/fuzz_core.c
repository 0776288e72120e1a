/* Fuzzing the firmware core so no input can hang or corrupt it.
 * Built with clang -fsanitize=fuzzer,address the libFuzzer entry point below is used as is;
 * built with gcc (Debian's default here, no clang), main() drives it with a seeded randomized
 * harness: random bytes, streams of valid requests, and valid requests mutated (bit flips,
 * insertions, deletions, truncation), under AddressSanitizer and UBSan.
 * Invariants after every input: every servo inside its calibrated limits, the receive buffer
 * bounded, every reply a well-formed frame, and no target moves unless the input held a
 * CRC-valid frame. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "brave_arm.h"

static brave_arm_t arm;
static uint32_t now_ms;
static unsigned long violations;

static void fail(const char *what) {
    fprintf(stderr, "fuzz_core: invariant broken: %s\n", what);
    violations++;
    abort();
}

/* An independent count of CRC-valid frames in the input (segments between zeros). */
static int valid_frames(const uint8_t *data, size_t size) {
    int valid = 0;
    size_t start = 0;
    for (size_t i = 0; i < size; i++) {
        if (data[i] != 0) continue;
        uint8_t dec[BRAVE_MAX_RX_PAYLOAD];
        int n = brave_cobs_decode(data + start, i - start, dec, sizeof dec);
        if (n >= 4) {
            uint16_t crc = (uint16_t)(dec[n - 2] | (dec[n - 1] << 8));
            if (crc == brave_crc16(dec, (size_t)n - 2)) valid++;
        }
        start = i + 1;
    }
    return valid;
}

static void check_reply(const uint8_t *out, size_t n) {
    if (n < 2 || n > BRAVE_MAX_FRAME || out[n - 1] != 0) fail("reply not a delimited frame");
    for (size_t i = 0; i + 1 < n; i++)
        if (out[i] == 0) fail("zero inside a reply");
    uint8_t dec[BRAVE_MAX_PAYLOAD + 4];
    int d = brave_cobs_decode(out, n - 1, dec, sizeof dec);
    if (d < 4) fail("reply does not decode");
    if ((uint16_t)(dec[d - 2] | (dec[d - 1] << 8)) != brave_crc16(dec, (size_t)d - 2)) fail("reply CRC");
}

static void check_state(void) {
    if (arm.rx.len > sizeof arm.rx.buf) fail("receive buffer overrun");
    for (int i = 0; i < BRAVE_N_SERVOS; i++) {
        const brave_cal_t *c = &arm.cal[i];
        if (!brave_cal_valid(c)) fail("calibration invalid");
        if (arm.target[i] < c->min || arm.target[i] > c->max) fail("target outside the limits");
        /* applied may still be slewing into limits narrowed by a calibration write */
        uint16_t w = brave_arm_pulse_half_us(&arm, (uint8_t)i);
        if (w < 2 * BRAVE_PULSE_MIN_US || w > 2 * BRAVE_PULSE_MAX_US) fail("pulse outside 544..2400 us");
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    static int started = 0;
    if (!started || (size && data[0] == 0xA5)) { /* occasionally a fresh board */
        brave_arm_init(&arm, BRAVE_BOARD_HOST, NULL, now_ms);
        started = 1;
    }
    int16_t before[BRAVE_N_SERVOS];
    memcpy(before, arm.target, sizeof before);
    /* a frame may have begun in the previous input: count frames over what is buffered + this */
    static uint8_t joined[BRAVE_RX_CAP + 4096];
    size_t carried = arm.rx.overflow ? 0 : arm.rx.len, joined_len = 0;
    if (carried + size <= sizeof joined) {
        memcpy(joined, arm.rx.buf, carried);
        memcpy(joined + carried, data, size);
        joined_len = carried + size;
    }
    uint8_t out[BRAVE_MAX_FRAME];
    for (size_t i = 0; i < size; i++) {
        size_t n = brave_arm_feed(&arm, data[i], now_ms, out);
        if (n) check_reply(out, n);
    }
    if (joined_len && memcmp(before, arm.target, sizeof before) != 0 && valid_frames(joined, joined_len) == 0)
        fail("a target moved without a valid frame");
    check_state();
    now_ms += size ? data[size - 1] : 1;
    brave_arm_tick(&arm, now_ms);
    check_state();
    return 0;
}

#ifndef BRAVE_LIBFUZZER
static uint64_t rng = 0x9E3779B97F4A7C15ull;
static uint32_t rnd(void) {
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (uint32_t)(rng >> 16);
}

static size_t random_request(uint8_t *out) {
    static const uint8_t types[] = {BRAVE_MSG_HELLO, BRAVE_MSG_PING, BRAVE_MSG_SET_TARGETS, BRAVE_MSG_ESTOP,
                                    BRAVE_MSG_RESUME, BRAVE_MSG_STATUS, BRAVE_MSG_CAL_READ, BRAVE_MSG_CAL_WRITE};
    uint8_t body[20];
    uint8_t type = (rnd() % 10 == 0) ? (uint8_t)rnd() : types[rnd() % sizeof types];
    size_t n;
    switch (type) {
    case BRAVE_MSG_HELLO: n = 1; body[0] = rnd() % 4 ? BRAVE_PROTO_VERSION : (uint8_t)rnd(); break;
    case BRAVE_MSG_SET_TARGETS: n = rnd() % 8 ? BRAVE_U11_BYTES(7) : 14; break;
    case BRAVE_MSG_CAL_WRITE: n = 9; break;
    case BRAVE_MSG_CAL_READ: n = 1; break;
    default: n = rnd() % 4 ? 0 : rnd() % 18;
    }
    if (type != BRAVE_MSG_HELLO)
        for (size_t i = 0; i < n; i++) body[i] = (uint8_t)rnd();
    if (type == BRAVE_MSG_CAL_WRITE || type == BRAVE_MSG_CAL_READ) body[0] = (uint8_t)(rnd() % 9);
    if (type == BRAVE_MSG_SET_TARGETS && n == BRAVE_U11_BYTES(7) && rnd() % 2) {
        int16_t t[7];
        for (size_t i = 0; i < 7; i++) t[i] = (int16_t)(rnd() % 2300 - 150);
        brave_pack_targets(t, 7, body);
    }
    return brave_frame_build(type, (uint8_t)rnd(), body, n, out);
}

int main(int argc, char **argv) {
    long runs = argc > 1 ? atol(argv[1]) : 100000;
    if (argc > 2) rng ^= (uint64_t)atoll(argv[2]) * 0x2545F4914F6CDD1Dull;
    uint8_t input[512];
    long bytes = 0;
    for (long r = 0; r < runs; r++) {
        size_t size = 0;
        int mode = (int)(rnd() % 3);
        if (mode == 0) { /* garbage */
            size = rnd() % 200;
            for (size_t i = 0; i < size; i++) input[i] = rnd() % 4 ? (uint8_t)rnd() : 0;
        } else {
            int frames = 1 + (int)(rnd() % 6);
            for (int f = 0; f < frames && size + BRAVE_MAX_FRAME < sizeof input - 64; f++)
                size += random_request(input + size);
            if (mode == 2) { /* mutate */
                int edits = 1 + (int)(rnd() % 4);
                for (int e = 0; e < edits && size > 0; e++) {
                    size_t at = rnd() % size;
                    switch (rnd() % 4) {
                    case 0: input[at] ^= (uint8_t)(1u << (rnd() % 8)); break;
                    case 1: input[at] = (uint8_t)rnd(); break;
                    case 2: memmove(input + at, input + at + 1, size - at - 1); size--; break;
                    default:
                        if (size < sizeof input) {
                            memmove(input + at + 1, input + at, size - at);
                            input[at] = (uint8_t)rnd();
                            size++;
                        }
                    }
                }
                if (rnd() % 4 == 0) size = rnd() % (size + 1); /* truncated */
            }
        }
        bytes += (long)size;
        LLVMFuzzerTestOneInput(input, size);
    }
    printf("fuzz_core: %ld inputs, %ld bytes, 0 invariant violations (crc errors %u, framing errors %u, "
           "frames ok %u)\n", runs, bytes, arm.crc_errors, arm.framing_errors, arm.frames_ok);
    return violations ? 1 : 0;
}
#endif
