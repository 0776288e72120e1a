/* The arm's firmware logic; see brave_arm.h and firmware/PROTOCOL.md. */
#include "brave_arm.h"

#include <string.h>

/* Defaults: the base may use the whole servo travel, the fingers all but a margin, the elbow
 * stops at the printed arm's mechanical limits (the twin's +-1.2 rad fit inside).
 * Park: base centred, forearm level (the twin's elbow 0 rad, its carrying pose), fingers open. */
static const brave_cal_t DEFAULT_CAL[BRAVE_N_SERVOS] = {
    {0, 0, 1800, 900},  /* base */
    {0, 200, 1600, 900}, /* elbow */
    {0, 50, 1750, 100}, {0, 50, 1750, 100}, {0, 50, 1750, 100}, {0, 50, 1750, 100},
    {0, 50, 1750, 100}, /* thumb, index, middle, ring, little */
};
/* Slew limits a little above the controller's own (MG996R ~0.17 s/60deg, SG90 ~0.10 s/60deg),
 * so the firmware only catches a runaway host and never fights the smoothed trajectory. */
static const uint16_t DEFAULT_SLEW[BRAVE_N_SERVOS] = {4000, 4000, 7000, 7000, 7000, 7000, 7000};

void brave_cal_defaults(brave_cal_t cal[BRAVE_N_SERVOS]) {
    memcpy(cal, DEFAULT_CAL, sizeof DEFAULT_CAL);
}

int brave_cal_valid(const brave_cal_t *c) {
    return c->min >= 0 && c->max <= BRAVE_ANGLE_MAX && c->min <= c->max && c->park >= c->min &&
           c->park <= c->max && c->offset >= -BRAVE_MAX_OFFSET && c->offset <= BRAVE_MAX_OFFSET;
}

void brave_cal_to_image(const brave_cal_t cal[BRAVE_N_SERVOS], uint8_t image[BRAVE_CAL_IMAGE_SIZE]) {
    image[0] = 'B';
    image[1] = 'R';
    image[2] = 1; /* layout version */
    image[3] = BRAVE_N_SERVOS;
    for (uint8_t i = 0; i < BRAVE_N_SERVOS; i++) {
        uint8_t *p = image + 4 + 8 * i;
        brave_put_i16(p, cal[i].offset);
        brave_put_i16(p + 2, cal[i].min);
        brave_put_i16(p + 4, cal[i].max);
        brave_put_i16(p + 6, cal[i].park);
    }
    uint16_t crc = brave_crc16(image, BRAVE_CAL_IMAGE_SIZE - 2);
    image[BRAVE_CAL_IMAGE_SIZE - 2] = (uint8_t)(crc & 0xFF);
    image[BRAVE_CAL_IMAGE_SIZE - 1] = (uint8_t)(crc >> 8);
}

int brave_cal_from_image(brave_cal_t cal[BRAVE_N_SERVOS], const uint8_t image[BRAVE_CAL_IMAGE_SIZE]) {
    if (image[0] != 'B' || image[1] != 'R' || image[2] != 1 || image[3] != BRAVE_N_SERVOS)
        return 0;
    uint16_t crc = brave_crc16(image, BRAVE_CAL_IMAGE_SIZE - 2);
    if ((uint8_t)(crc & 0xFF) != image[BRAVE_CAL_IMAGE_SIZE - 2] ||
        (uint8_t)(crc >> 8) != image[BRAVE_CAL_IMAGE_SIZE - 1])
        return 0;
    brave_cal_t tmp[BRAVE_N_SERVOS];
    for (uint8_t i = 0; i < BRAVE_N_SERVOS; i++) {
        const uint8_t *p = image + 4 + 8 * i;
        tmp[i].offset = brave_get_i16(p);
        tmp[i].min = brave_get_i16(p + 2);
        tmp[i].max = brave_get_i16(p + 4);
        tmp[i].park = brave_get_i16(p + 6);
        if (!brave_cal_valid(&tmp[i]))
            return 0;
    }
    memcpy(cal, tmp, sizeof tmp);
    return 1;
}

void brave_arm_init(brave_arm_t *arm, uint8_t board, const uint8_t *cal_image, uint32_t now_ms) {
    memset(arm, 0, sizeof *arm);
    arm->board = board;
    if (!cal_image || !brave_cal_from_image(arm->cal, cal_image)) {
        brave_cal_defaults(arm->cal);
        arm->flags |= BRAVE_FLAG_CAL_DEFAULT;
    }
    memcpy(arm->slew, DEFAULT_SLEW, sizeof DEFAULT_SLEW);
    for (uint8_t i = 0; i < BRAVE_N_SERVOS; i++)
        arm->applied[i] = arm->target[i] = arm->cal[i].park;
    arm->last_step_ms = arm->now_ms = now_ms;
    brave_rx_reset(&arm->rx);
}

uint16_t brave_angle_to_half_us(int16_t tenths) {
    if (tenths < 0)
        tenths = 0;
    if (tenths > BRAVE_ANGLE_MAX)
        tenths = BRAVE_ANGLE_MAX;
    const uint32_t span = 2u * (BRAVE_PULSE_MAX_US - BRAVE_PULSE_MIN_US);
    return (uint16_t)(2u * BRAVE_PULSE_MIN_US +
                      ((uint32_t)tenths * span + BRAVE_ANGLE_MAX / 2) / BRAVE_ANGLE_MAX);
}

uint16_t brave_arm_pulse_half_us(const brave_arm_t *arm, uint8_t i) {
    return brave_angle_to_half_us((int16_t)(arm->applied[i] + arm->cal[i].offset));
}

uint8_t brave_arm_flags(const brave_arm_t *arm) {
    uint8_t f = arm->flags;
    if (arm->clamped)
        f |= BRAVE_FLAG_CLAMPED;
    for (uint8_t i = 0; i < BRAVE_N_SERVOS; i++)
        if (arm->applied[i] != arm->target[i])
            f |= BRAVE_FLAG_MOVING;
    return f;
}

static void hold_here(brave_arm_t *arm) {
    memcpy(arm->target, arm->applied, sizeof arm->target);
}

static int16_t step_toward(int16_t from, int16_t to, uint16_t max_step) {
    int32_t d = (int32_t)to - from;
    if (d > (int32_t)max_step)
        d = max_step;
    if (d < -(int32_t)max_step)
        d = -(int32_t)max_step;
    return (int16_t)(from + d);
}

void brave_arm_tick(brave_arm_t *arm, uint32_t now_ms) {
    arm->now_ms = now_ms;
    if ((arm->flags & (BRAVE_FLAG_LINKED | BRAVE_FLAG_WATCHDOG | BRAVE_FLAG_ESTOP)) == BRAVE_FLAG_LINKED &&
        arm->armed && (uint32_t)(now_ms - arm->last_target_ms) >= BRAVE_WATCHDOG_MS) {
        arm->flags |= BRAVE_FLAG_WATCHDOG;
        arm->trip_ms = now_ms;
        arm->watchdog_trips++;
        hold_here(arm);
    }
    if ((arm->flags & (BRAVE_FLAG_WATCHDOG | BRAVE_FLAG_PARKED | BRAVE_FLAG_ESTOP)) == BRAVE_FLAG_WATCHDOG &&
        (uint32_t)(now_ms - arm->trip_ms) >= BRAVE_PARK_AFTER_MS) {
        arm->flags |= BRAVE_FLAG_PARKED;
        for (uint8_t i = 0; i < BRAVE_N_SERVOS; i++)
            arm->target[i] = arm->cal[i].park;
    }
    uint32_t behind = now_ms - arm->last_step_ms;
    if (behind < BRAVE_STEP_MS)
        return;
    uint8_t steps = behind >= 5u * BRAVE_STEP_MS ? 5 : (uint8_t)(behind / BRAVE_STEP_MS);
    arm->last_step_ms = behind >= 5u * BRAVE_STEP_MS ? now_ms : arm->last_step_ms + steps * BRAVE_STEP_MS;
    if (arm->flags & BRAVE_FLAG_ESTOP)
        return; /* frozen */
    for (uint8_t i = 0; i < BRAVE_N_SERVOS; i++) {
        uint16_t rate = (arm->flags & BRAVE_FLAG_PARKED) ? BRAVE_PARK_RATE : arm->slew[i];
        /* rate x 20 ms x steps / 1000 as one 16-bit division (~12 us on the AVR against ~40 us
         * for a 32-bit one, seven times per servo frame): rate x steps <= 7000 x 5 fits */
        uint16_t max_step = (uint16_t)((uint16_t)(rate * (uint16_t)steps) / (uint16_t)(1000u / BRAVE_STEP_MS));
        arm->applied[i] = step_toward(arm->applied[i], arm->target[i], max_step);
    }
}

static size_t nack(uint8_t seq, uint8_t req, uint8_t code, uint8_t *out) {
    uint8_t body[2] = {req, code};
    return brave_frame_build(BRAVE_MSG_NACK, seq, body, 2, out);
}

static size_t telemetry(const brave_arm_t *arm, uint8_t seq, uint8_t *out) {
    uint8_t body[1 + BRAVE_U11_BYTES(BRAVE_N_SERVOS) + 3];
    body[0] = brave_arm_flags(arm);
    uint8_t *c = body + 1 + brave_pack_u11(arm->applied, BRAVE_N_SERVOS, body + 1);
    /* low bytes of the counters (the host accumulates the wrapping deltas; STATUS has them whole):
     * three bytes less on the wire keep the round trip short */
    c[0] = (uint8_t)arm->crc_errors;
    c[1] = (uint8_t)arm->framing_errors;
    c[2] = (uint8_t)arm->out_of_range;
    return brave_frame_build(BRAVE_MSG_TELEMETRY, seq, body, sizeof body, out);
}

static size_t status(const brave_arm_t *arm, uint8_t seq, uint8_t *out) {
    uint8_t body[1 + 4 * BRAVE_N_SERVOS + 10 + 4];
    uint8_t *p = body;
    *p++ = brave_arm_flags(arm);
    for (uint8_t i = 0; i < BRAVE_N_SERVOS; i++, p += 2)
        brave_put_i16(p, arm->applied[i]);
    for (uint8_t i = 0; i < BRAVE_N_SERVOS; i++, p += 2)
        brave_put_i16(p, arm->target[i]);
    const uint16_t counters[5] = {arm->crc_errors, arm->framing_errors, arm->out_of_range,
                                  arm->watchdog_trips, arm->frames_ok};
    for (uint8_t i = 0; i < 5; i++, p += 2)
        brave_put_i16(p, (int16_t)counters[i]);
    for (uint8_t i = 0; i < 4; i++)
        *p++ = (uint8_t)(arm->now_ms >> (8 * i));
    return brave_frame_build(BRAVE_MSG_STATUS_REPLY, seq, body, sizeof body, out);
}

static size_t cal_reply(const brave_arm_t *arm, uint8_t seq, uint8_t i, uint8_t *out) {
    uint8_t body[9];
    body[0] = i;
    brave_put_i16(body + 1, arm->cal[i].offset);
    brave_put_i16(body + 3, arm->cal[i].min);
    brave_put_i16(body + 5, arm->cal[i].max);
    brave_put_i16(body + 7, arm->cal[i].park);
    return brave_frame_build(BRAVE_MSG_CAL, seq, body, sizeof body, out);
}

static size_t set_targets(brave_arm_t *arm, uint8_t seq, const uint8_t *body, uint32_t now_ms, uint8_t *out) {
    if (!(arm->flags & BRAVE_FLAG_ESTOP)) {
        arm->clamped = 0;
        for (uint8_t i = 0; i < BRAVE_N_SERVOS; i++) {
            int16_t t = brave_target_from_wire(brave_get_u11(body, i));
            if (t < arm->cal[i].min || t > arm->cal[i].max) {
                t = t < arm->cal[i].min ? arm->cal[i].min : arm->cal[i].max;
                arm->out_of_range++;
                arm->clamped = 1;
            }
            arm->target[i] = t;
        }
        arm->flags &= (uint8_t)~(BRAVE_FLAG_WATCHDOG | BRAVE_FLAG_PARKED);
        arm->last_target_ms = now_ms;
        arm->armed = 1;
    }
    return telemetry(arm, seq, out);
}

static size_t handle(brave_arm_t *arm, const uint8_t *p, int n, uint32_t now_ms, uint8_t *out) {
    uint8_t type = p[0], seq = p[1];
    const uint8_t *body = p + 2;
    size_t len = (size_t)n - 2;
    uint8_t linked = arm->flags & BRAVE_FLAG_LINKED;
    switch (type) {
    case BRAVE_MSG_HELLO:
        if (len != 1)
            return nack(seq, type, BRAVE_NACK_LENGTH, out);
        if (body[0] != BRAVE_PROTO_VERSION) {
            arm->flags &= (uint8_t)~BRAVE_FLAG_LINKED;
            return nack(seq, type, BRAVE_NACK_VERSION, out);
        }
        arm->flags |= BRAVE_FLAG_LINKED;
        arm->armed = 0; /* a new host: the watchdog waits for its first target frame */
        {
            uint8_t v[5] = {BRAVE_PROTO_VERSION, BRAVE_FW_MAJOR, BRAVE_FW_MINOR, arm->board, BRAVE_N_SERVOS};
            return brave_frame_build(BRAVE_MSG_VERSION, seq, v, sizeof v, out);
        }
    case BRAVE_MSG_PING:
        if (len > BRAVE_PING_MAX)
            return nack(seq, type, BRAVE_NACK_LENGTH, out);
        return brave_frame_build(BRAVE_MSG_PONG, seq, body, len, out);
    case BRAVE_MSG_SET_TARGETS:
        if (len != BRAVE_U11_BYTES(BRAVE_N_SERVOS))
            return nack(seq, type, BRAVE_NACK_LENGTH, out);
        if (!linked)
            return nack(seq, type, BRAVE_NACK_NOT_LINKED, out);
        return set_targets(arm, seq, body, now_ms, out);
    case BRAVE_MSG_ESTOP: /* always obeyed, linked or not */
        if (len != 0)
            return nack(seq, type, BRAVE_NACK_LENGTH, out);
        arm->flags |= BRAVE_FLAG_ESTOP;
        hold_here(arm);
        return telemetry(arm, seq, out);
    case BRAVE_MSG_RESUME:
        if (len != 0)
            return nack(seq, type, BRAVE_NACK_LENGTH, out);
        if (!linked)
            return nack(seq, type, BRAVE_NACK_NOT_LINKED, out);
        arm->flags &= (uint8_t)~(BRAVE_FLAG_ESTOP | BRAVE_FLAG_WATCHDOG | BRAVE_FLAG_PARKED);
        hold_here(arm);
        arm->armed = 0;
        return telemetry(arm, seq, out);
    case BRAVE_MSG_STATUS:
        if (len != 0)
            return nack(seq, type, BRAVE_NACK_LENGTH, out);
        return status(arm, seq, out);
    case BRAVE_MSG_CAL_READ:
        if (len != 1)
            return nack(seq, type, BRAVE_NACK_LENGTH, out);
        if (body[0] >= BRAVE_N_SERVOS)
            return nack(seq, type, BRAVE_NACK_ARGUMENT, out);
        return cal_reply(arm, seq, body[0], out);
    case BRAVE_MSG_CAL_WRITE: {
        if (len != 9)
            return nack(seq, type, BRAVE_NACK_LENGTH, out);
        if (!linked)
            return nack(seq, type, BRAVE_NACK_NOT_LINKED, out);
        brave_cal_t c = {brave_get_i16(body + 1), brave_get_i16(body + 3), brave_get_i16(body + 5),
                         brave_get_i16(body + 7)};
        uint8_t i = body[0];
        if (i >= BRAVE_N_SERVOS || !brave_cal_valid(&c))
            return nack(seq, type, BRAVE_NACK_ARGUMENT, out);
        arm->cal[i] = c;
        arm->flags &= (uint8_t)~BRAVE_FLAG_CAL_DEFAULT;
        arm->cal_dirty = 1;
        /* keep the servo inside its new limits */
        if (arm->target[i] < c.min) arm->target[i] = c.min;
        if (arm->target[i] > c.max) arm->target[i] = c.max;
        return cal_reply(arm, seq, i, out);
    }
    default:
        return nack(seq, type, BRAVE_NACK_UNKNOWN, out);
    }
}

size_t brave_arm_feed(brave_arm_t *arm, uint8_t byte, uint32_t now_ms, uint8_t *out) {
    uint8_t payload[BRAVE_MAX_RX_PAYLOAD];
    int n = brave_rx_feed(&arm->rx, byte, payload, sizeof payload);
    if (n == BRAVE_RX_NONE)
        return 0;
    if (n == BRAVE_RX_ERR_CRC) {
        arm->crc_errors++;
        return 0;
    }
    if (n < 2) {
        arm->framing_errors++;
        return 0;
    }
    arm->frames_ok++;
    return handle(arm, payload, n, now_ms, out);
}
