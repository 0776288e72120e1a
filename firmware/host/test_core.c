/* Host unit tests of the protocol core and the arm logic (the code the firmware runs). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "brave_arm.h"

static int failures = 0;
#define CHECK(cond)                                                              \
    do {                                                                         \
        if (!(cond)) {                                                           \
            fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
            failures++;                                                          \
        }                                                                        \
    } while (0)

/* Decoded reply of the last request. */
static uint8_t reply[BRAVE_MAX_PAYLOAD];
static int reply_len;

/* Send a request frame byte by byte; decode the reply (if any) with a host-side receiver. */
static int request(brave_arm_t *arm, uint8_t type, uint8_t seq, const uint8_t *body, size_t n, uint32_t now) {
    uint8_t frame[BRAVE_MAX_FRAME], out[BRAVE_MAX_FRAME];
    size_t len = brave_frame_build(type, seq, body, n, frame);
    size_t out_len = 0;
    for (size_t i = 0; i < len; i++) {
        size_t r = brave_arm_feed(arm, frame[i], now, out);
        if (r) out_len = r;
    }
    reply_len = 0;
    if (!out_len) return 0;
    CHECK(out[out_len - 1] == 0);
    uint8_t raw[BRAVE_MAX_PAYLOAD + 4];
    int d = brave_cobs_decode(out, out_len - 1, raw, sizeof raw);
    CHECK(d >= 4);
    uint16_t crc = (uint16_t)(raw[d - 2] | (raw[d - 1] << 8));
    CHECK(crc == brave_crc16(raw, (size_t)d - 2));
    reply_len = d - 2;
    memcpy(reply, raw, (size_t)reply_len);
    return reply_len;
}

static void set_targets(brave_arm_t *arm, const int16_t t[7], uint8_t seq, uint32_t now) {
    uint8_t body[BRAVE_U11_BYTES(7)];
    CHECK(brave_pack_targets(t, 7, body) == sizeof body);
    request(arm, BRAVE_MSG_SET_TARGETS, seq, body, sizeof body, now);
}

static void link_up(brave_arm_t *arm, uint32_t now) {
    uint8_t v = BRAVE_PROTO_VERSION;
    request(arm, BRAVE_MSG_HELLO, 1, &v, 1, now);
    CHECK(reply_len == 7 && reply[0] == BRAVE_MSG_VERSION && reply[2] == BRAVE_PROTO_VERSION);
}

static void run_until(brave_arm_t *arm, uint32_t *now, uint32_t until) {
    for (; *now <= until; (*now)++) brave_arm_tick(arm, *now);
    (*now)--;
}

static void test_crc_and_cobs(void) {
    CHECK(brave_crc16((const uint8_t *)"123456789", 9) == 0x29B1); /* CCITT-FALSE check value */
    uint8_t in[300], enc[310], dec[300];
    for (int n = 0; n <= 300; n += 7) {
        for (int i = 0; i < n; i++) in[i] = (uint8_t)((i * 37) % 3 == 0 ? 0 : i);
        size_t e = brave_cobs_encode(in, (size_t)n, enc);
        for (size_t i = 0; i < e; i++) CHECK(enc[i] != 0);
        CHECK(brave_cobs_decode(enc, e, dec, sizeof dec) == n);
        CHECK(memcmp(in, dec, (size_t)n) == 0);
    }
    uint8_t bad[] = {0x05, 1, 2};
    CHECK(brave_cobs_decode(bad, 3, dec, sizeof dec) == -1);
}

static void test_handshake_required(void) {
    brave_arm_t arm;
    brave_arm_init(&arm, BRAVE_BOARD_HOST, NULL, 0);
    CHECK(arm.flags & BRAVE_FLAG_CAL_DEFAULT);
    int16_t t[7] = {1000, 1000, 1000, 1000, 1000, 1000, 1000};
    set_targets(&arm, t, 2, 0);
    CHECK(reply[0] == BRAVE_MSG_NACK && reply[3] == BRAVE_NACK_NOT_LINKED);
    uint8_t wrong = BRAVE_PROTO_VERSION + 1;
    request(&arm, BRAVE_MSG_HELLO, 3, &wrong, 1, 0);
    CHECK(reply[0] == BRAVE_MSG_NACK && reply[3] == BRAVE_NACK_VERSION);
    link_up(&arm, 0);
    set_targets(&arm, t, 4, 0);
    CHECK(reply[0] == BRAVE_MSG_TELEMETRY && reply[1] == 4 && reply_len == 2 + 1 + 10 + 3);
}

static void test_slew_and_limits(void) {
    brave_arm_t arm;
    uint32_t now = 0;
    brave_arm_init(&arm, BRAVE_BOARD_HOST, NULL, now);
    link_up(&arm, now);
    int16_t t[7] = {1800, 1700, 900, 900, 900, 900, 2000}; /* elbow above 1600, little above 1800 */
    set_targets(&arm, t, 5, now);
    CHECK(reply[2] & BRAVE_FLAG_CLAMPED);
    CHECK(arm.out_of_range == 2 && arm.target[1] == 1600 && arm.target[6] == 1750);
    run_until(&arm, &now, 20);
    CHECK(arm.applied[0] == 900 + 80);  /* 400 deg/s for one 20 ms step */
    CHECK(arm.applied[2] == 100 + 140); /* 700 deg/s */
    for (uint32_t k = 1; k <= 20; k++) { set_targets(&arm, t, (uint8_t)k, now); run_until(&arm, &now, now + 20); }
    CHECK(arm.applied[0] == 1800 && arm.applied[1] == 1600 && arm.applied[6] == 1750);
    CHECK(!(brave_arm_flags(&arm) & BRAVE_FLAG_MOVING));
    CHECK(brave_angle_to_half_us(0) == 1088 && brave_angle_to_half_us(1800) == 4800);
    CHECK(brave_angle_to_half_us(900) == 2944); /* 1472 us */
}

static void test_watchdog_holds_then_parks(void) {
    brave_arm_t arm;
    uint32_t now = 0;
    brave_arm_init(&arm, BRAVE_BOARD_HOST, NULL, now);
    link_up(&arm, now);
    int16_t t[7] = {1700, 1400, 1500, 1500, 1500, 1500, 1500};
    set_targets(&arm, t, 1, now);
    uint32_t last = now;
    run_until(&arm, &now, last + BRAVE_WATCHDOG_MS - 1);
    CHECK(!(arm.flags & BRAVE_FLAG_WATCHDOG));
    int16_t before = arm.applied[0];
    run_until(&arm, &now, last + BRAVE_WATCHDOG_MS);
    CHECK(arm.flags & BRAVE_FLAG_WATCHDOG);
    CHECK(arm.watchdog_trips == 1);
    run_until(&arm, &now, last + BRAVE_WATCHDOG_MS + BRAVE_PARK_AFTER_MS - 1);
    CHECK(arm.applied[0] == before || arm.applied[0] == arm.target[0]); /* holding */
    CHECK(!(arm.flags & BRAVE_FLAG_PARKED));
    run_until(&arm, &now, last + 20000);
    CHECK(arm.flags & BRAVE_FLAG_PARKED);
    for (int i = 0; i < 7; i++) CHECK(arm.applied[i] == arm.cal[i].park);
    set_targets(&arm, t, 2, now); /* a valid frame resumes */
    CHECK(!(arm.flags & (BRAVE_FLAG_WATCHDOG | BRAVE_FLAG_PARKED)));
}

static void test_estop(void) {
    brave_arm_t arm;
    uint32_t now = 0;
    brave_arm_init(&arm, BRAVE_BOARD_HOST, NULL, now);
    int16_t t[7] = {1700, 1400, 1500, 1500, 1500, 1500, 1500};
    request(&arm, BRAVE_MSG_ESTOP, 9, NULL, 0, now); /* obeyed even before the handshake */
    CHECK(reply[0] == BRAVE_MSG_TELEMETRY && (reply[2] & BRAVE_FLAG_ESTOP));
    link_up(&arm, now);
    set_targets(&arm, t, 10, now);
    run_until(&arm, &now, 500);
    CHECK(arm.applied[0] == 900); /* frozen */
    request(&arm, BRAVE_MSG_RESUME, 11, NULL, 0, now);
    CHECK(!(reply[2] & BRAVE_FLAG_ESTOP));
    set_targets(&arm, t, 12, now);
    run_until(&arm, &now, now + 40);
    CHECK(arm.applied[0] > 900);
}

static void test_corruption_never_moves(void) {
    brave_arm_t arm;
    brave_arm_init(&arm, BRAVE_BOARD_HOST, NULL, 0);
    link_up(&arm, 0);
    uint8_t body[BRAVE_U11_BYTES(7)], frame[BRAVE_MAX_FRAME], out[BRAVE_MAX_FRAME];
    const int16_t t[7] = {1200, 1200, 1200, 1200, 1200, 1200, 1200};
    brave_pack_targets(t, 7, body);
    size_t len = brave_frame_build(BRAVE_MSG_SET_TARGETS, 7, body, sizeof body, frame);
    CHECK(len == 16); /* protocol 3: 16 bytes on the wire */
    for (size_t pos = 0; pos + 1 < len; pos++) {
        for (int bit = 0; bit < 8; bit++) {
            uint8_t bad[BRAVE_MAX_FRAME];
            memcpy(bad, frame, len);
            bad[pos] ^= (uint8_t)(1u << bit);
            for (size_t i = 0; i < len; i++) brave_arm_feed(&arm, bad[i], 0, out);
            brave_arm_feed(&arm, 0, 0, out); /* resync in case the flip made a zero */
            for (int s = 0; s < 7; s++) CHECK(arm.target[s] == arm.cal[s].park);
        }
    }
    for (size_t cut = 1; cut + 1 < len; cut++) { /* truncated, then a delimiter */
        for (size_t i = 0; i < cut; i++) brave_arm_feed(&arm, frame[i], 0, out);
        brave_arm_feed(&arm, 0, 0, out);
        for (int s = 0; s < 7; s++) CHECK(arm.target[s] == arm.cal[s].park);
    }
    CHECK(arm.crc_errors + arm.framing_errors > 0);
    for (size_t i = 0; i < len; i++) brave_arm_feed(&arm, frame[i], 0, out); /* then a good one */
    for (int s = 0; s < 7; s++) CHECK(arm.target[s] == 1200);
}

static void test_calibration(void) {
    brave_arm_t arm;
    brave_arm_init(&arm, BRAVE_BOARD_HOST, NULL, 0);
    link_up(&arm, 0);
    uint8_t body[9] = {1};
    brave_put_i16(body + 1, 25);
    brave_put_i16(body + 3, 400);
    brave_put_i16(body + 5, 1400);
    brave_put_i16(body + 7, 500);
    request(&arm, BRAVE_MSG_CAL_WRITE, 20, body, 9, 0);
    CHECK(reply[0] == BRAVE_MSG_CAL && reply[2] == 1 && arm.cal_dirty);
    brave_put_i16(body + 7, 1500); /* park outside the limits */
    request(&arm, BRAVE_MSG_CAL_WRITE, 21, body, 9, 0);
    CHECK(reply[0] == BRAVE_MSG_NACK && reply[3] == BRAVE_NACK_ARGUMENT);
    uint8_t image[BRAVE_CAL_IMAGE_SIZE];
    brave_cal_to_image(arm.cal, image);
    brave_arm_t again;
    brave_arm_init(&again, BRAVE_BOARD_HOST, image, 0);
    CHECK(!(again.flags & BRAVE_FLAG_CAL_DEFAULT));
    CHECK(again.cal[1].offset == 25 && again.cal[1].min == 400 && again.cal[1].park == 500);
    CHECK(again.applied[1] == 500);
    CHECK(brave_arm_pulse_half_us(&again, 1) == brave_angle_to_half_us(525));
    image[10] ^= 1;
    brave_arm_init(&again, BRAVE_BOARD_HOST, image, 0);
    CHECK(again.flags & BRAVE_FLAG_CAL_DEFAULT);
    uint8_t idx = 1;
    request(&arm, BRAVE_MSG_CAL_READ, 22, &idx, 1, 0);
    CHECK(reply[0] == BRAVE_MSG_CAL && brave_get_i16(reply + 3) == 25);
}

/* TELEMETRY's 11-bit angles: every value comes back, out-of-range ones clamped to 0..2047. */
static void test_pack_u11(void) {
    const int16_t v[7] = {0, 1800, 2047, 1, 1024, -5, 3000};
    const int16_t want[7] = {0, 1800, 2047, 1, 1024, 0, 2047};
    uint8_t out[10];
    CHECK(brave_pack_u11(v, 7, out) == 10 && BRAVE_U11_BYTES(7) == 10);
    for (int i = 0; i < 7; i++) {
        uint32_t x = 0;
        for (int b = 0; b < 11; b++) {
            int bit = 11 * i + b;
            x |= (uint32_t)((out[bit / 8] >> (bit % 8)) & 1) << b;
        }
        CHECK(x == (uint32_t)want[i]);
    }
    CHECK((out[9] >> 5) == 0); /* the three spare bits stay zero */
    for (uint8_t i = 0; i < 7; i++) CHECK(brave_get_u11(out, i) == (uint16_t)want[i]);
}

/* SET_TARGETS (protocol 3): packed targets; one below 0 is clamped and counted like any other
 * out-of-range one, one above 2046 too. */
static void test_packed_targets(void) {
    const int16_t t[7] = {-300, 2500, 0, 2046, 1750, -1, 900};
    uint8_t body[BRAVE_U11_BYTES(7)];
    CHECK(brave_pack_targets(t, 7, body) == 10);
    CHECK(brave_target_from_wire(brave_get_u11(body, 0)) == -1);
    CHECK(brave_target_from_wire(brave_get_u11(body, 1)) == 2046);
    CHECK(brave_target_from_wire(brave_get_u11(body, 3)) == 2046);
    CHECK(brave_target_from_wire(brave_get_u11(body, 6)) == 900);
    brave_arm_t arm;
    brave_arm_init(&arm, BRAVE_BOARD_HOST, NULL, 0);
    link_up(&arm, 0);
    set_targets(&arm, t, 3, 0);
    CHECK(reply[0] == BRAVE_MSG_TELEMETRY && (reply[2] & BRAVE_FLAG_CLAMPED));
    /* base -300 -> 0 is inside base's 0..1800 after clamping: still counted (below 0 is below min) */
    CHECK(arm.target[0] == 0 && arm.target[1] == 1600 && arm.target[2] == 50 && arm.target[3] == 1750);
    CHECK(arm.target[4] == 1750 && arm.target[5] == 50 && arm.target[6] == 900);
    CHECK(arm.out_of_range == 5);
    uint8_t old_body[14] = {0}; /* a protocol-2 body (7 x i16) is refused, not misread */
    request(&arm, BRAVE_MSG_SET_TARGETS, 4, old_body, sizeof old_body, 0);
    CHECK(reply[0] == BRAVE_MSG_NACK && reply[3] == BRAVE_NACK_LENGTH);
}

int main(void) {
    test_crc_and_cobs();
    test_pack_u11();
    test_packed_targets();
    test_handshake_required();
    test_slew_and_limits();
    test_watchdog_holds_then_parks();
    test_estop();
    test_corruption_never_moves();
    test_calibration();
    if (failures) {
        fprintf(stderr, "test_core: %d failure(s)\n", failures);
        return 1;
    }
    printf("test_core: all passed\n");
    return 0;
}
