/* BRAVE wire protocol: COBS framing, CRC-16/CCITT-FALSE, message numbers (firmware/PROTOCOL.md).
 * Plain C99 so the same code runs on the AVR and on the host (unit tests, fuzzing). */
#ifndef BRAVE_PROTO_H
#define BRAVE_PROTO_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define BRAVE_PROTO_VERSION 3
#define BRAVE_FW_MAJOR 1
#define BRAVE_FW_MINOR 0
#define BRAVE_N_SERVOS 7

/* Largest decoded payload (type, seq, body, crc) either side ever sends. */
#define BRAVE_MAX_PAYLOAD 64
/* Largest decoded payload the firmware accepts (longest request is PING with 16 bytes). */
#define BRAVE_MAX_RX_PAYLOAD 24
#define BRAVE_COBS_MAX(n) ((n) + (n) / 254 + 1)
#define BRAVE_RX_CAP BRAVE_COBS_MAX(BRAVE_MAX_RX_PAYLOAD)
#define BRAVE_MAX_FRAME (BRAVE_COBS_MAX(BRAVE_MAX_PAYLOAD) + 1)
#define BRAVE_PING_MAX 16

/* Host -> firmware */
enum {
    BRAVE_MSG_HELLO = 0x01,       /* [host protocol version u8] -> VERSION */
    BRAVE_MSG_PING = 0x02,        /* [0..16 bytes] -> PONG (echo) */
    BRAVE_MSG_SET_TARGETS = 0x10, /* [7 x u11 tenths of a degree, 10 bytes; 0x7FF: below 0] -> TELEMETRY */
    BRAVE_MSG_ESTOP = 0x11,       /* [] -> TELEMETRY */
    BRAVE_MSG_RESUME = 0x12,      /* [] -> TELEMETRY */
    BRAVE_MSG_STATUS = 0x13,      /* [] -> STATUS */
    BRAVE_MSG_CAL_READ = 0x20,    /* [servo u8] -> CAL */
    BRAVE_MSG_CAL_WRITE = 0x21,   /* [servo u8, offset, min, max, park i16] -> CAL */
};
/* Firmware -> host */
enum {
    BRAVE_MSG_VERSION = 0x81,   /* [proto, fw major, fw minor, board, n servos] */
    BRAVE_MSG_PONG = 0x82,
    BRAVE_MSG_TELEMETRY = 0x90, /* [flags u8, applied 7 x u11 (10 bytes), crc err, framing err, out of range: u8 each, wrapping] */
    BRAVE_MSG_STATUS_REPLY = 0x91,
    BRAVE_MSG_CAL = 0xA0,       /* [servo u8, offset, min, max, park i16] */
    BRAVE_MSG_NACK = 0xFF,      /* [request type u8, code u8] */
};
enum {
    BRAVE_NACK_UNKNOWN = 1,
    BRAVE_NACK_LENGTH = 2,
    BRAVE_NACK_VERSION = 3,
    BRAVE_NACK_ARGUMENT = 4,
    BRAVE_NACK_NOT_LINKED = 5,
};
/* Status flags in TELEMETRY and STATUS. */
enum {
    BRAVE_FLAG_ESTOP = 0x01,
    BRAVE_FLAG_WATCHDOG = 0x02,
    BRAVE_FLAG_PARKED = 0x04,
    BRAVE_FLAG_CLAMPED = 0x08,
    BRAVE_FLAG_MOVING = 0x10,
    BRAVE_FLAG_LINKED = 0x20,
    BRAVE_FLAG_CAL_DEFAULT = 0x40,
};
enum { BRAVE_BOARD_HOST = 0, BRAVE_BOARD_UNO = 1, BRAVE_BOARD_MEGA = 2 };

/* Receive results of brave_rx_feed. */
enum {
    BRAVE_RX_NONE = 0,
    BRAVE_RX_ERR_FRAMING = -1, /* bad COBS, too long or too short: garbage on the line */
    BRAVE_RX_ERR_CRC = -2,
};

uint16_t brave_crc16(const uint8_t *data, size_t n);
/* COBS-encode n bytes into out (room for BRAVE_COBS_MAX(n)); no delimiter. Returns length. */
size_t brave_cobs_encode(const uint8_t *in, size_t n, uint8_t *out);
/* Decode a COBS block (no delimiter). Returns decoded length, or -1 if malformed or too long. */
int brave_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap);

typedef struct {
    uint8_t buf[BRAVE_RX_CAP];
    uint8_t len;
    uint8_t overflow;
} brave_rx_t;

void brave_rx_reset(brave_rx_t *rx);
/* Feed one byte. On a delimiter returns the payload length (type, seq, body; CRC checked and
 * removed) copied into payload, or a BRAVE_RX_ERR_*; BRAVE_RX_NONE otherwise and for empty frames. */
int brave_rx_feed(brave_rx_t *rx, uint8_t byte, uint8_t *payload, size_t cap);

/* Build a whole frame (COBS of type, seq, body, CRC; then 0x00) into out (BRAVE_MAX_FRAME bytes).
 * Returns its length, or 0 if the body is too long. */
size_t brave_frame_build(uint8_t type, uint8_t seq, const uint8_t *body, size_t n, uint8_t *out);

static inline void brave_put_i16(uint8_t *p, int16_t v) {
    p[0] = (uint8_t)((uint16_t)v & 0xFF);
    p[1] = (uint8_t)((uint16_t)v >> 8);
}
static inline int16_t brave_get_i16(const uint8_t *p) {
    return (int16_t)(uint16_t)(p[0] | ((uint16_t)p[1] << 8));
}

/* Angles 0..1800 need 11 bits: TELEMETRY packs its seven into 10 bytes instead of 14, four
 * bytes (0.35 ms at 115200 baud) less on every acknowledgement. Value i takes bits 11i..11i+10
 * of a little-endian bit string; values are clamped to 0..2047 first. Returns the bytes written,
 * (11 n + 7) / 8. */
static inline uint8_t brave_pack_u11(const int16_t *v, uint8_t n, uint8_t *out) {
    uint32_t acc = 0;
    uint8_t bits = 0, k = 0;
    for (uint8_t i = 0; i < n; i++) {
        uint16_t x = v[i] < 0 ? 0 : v[i] > 2047 ? 2047 : (uint16_t)v[i];
        acc |= (uint32_t)x << bits;
        bits += 11;
        while (bits >= 8) {
            out[k++] = (uint8_t)(acc & 0xFF);
            acc >>= 8;
            bits -= 8;
        }
    }
    if (bits)
        out[k++] = (uint8_t)(acc & 0xFF);
    return k;
}
#define BRAVE_U11_BYTES(n) ((11 * (n) + 7) / 8)

/* Value i of a brave_pack_u11 bit string (which holds at least i + 1 values). */
static inline uint16_t brave_get_u11(const uint8_t *in, uint8_t i) {
    uint16_t bit = (uint16_t)(11u * i);
    uint8_t k = (uint8_t)(bit >> 3), s = (uint8_t)(bit & 7);
    uint32_t acc = (uint32_t)in[k] | ((uint32_t)in[k + 1] << 8);
    if (s > 5) /* the value reaches into a third byte */
        acc |= (uint32_t)in[k + 2] << 16;
    return (uint16_t)((acc >> s) & 0x7FF);
}

/* SET_TARGETS (protocol 3) packs its seven targets the same way: 10 bytes instead of 14, a
 * 16-byte frame instead of 20. Targets 0..2046 go as they are, anything above as 2046 (beyond
 * every limit all the same) and anything below 0 as BRAVE_TARGET_BELOW, which reads as -1:
 * below every limit, so it is clamped and counted exactly as the value itself would be. */
#define BRAVE_TARGET_BELOW 0x7FF
#define BRAVE_TARGET_WIRE_MAX 2046
static inline int16_t brave_target_from_wire(uint16_t w) {
    return w == BRAVE_TARGET_BELOW ? -1 : (int16_t)w;
}
static inline uint8_t brave_pack_targets(const int16_t *t, uint8_t n, uint8_t *out) {
    int16_t w[BRAVE_N_SERVOS];
    for (uint8_t i = 0; i < n && i < BRAVE_N_SERVOS; i++)
        w[i] = t[i] < 0 ? BRAVE_TARGET_BELOW : t[i] > BRAVE_TARGET_WIRE_MAX ? BRAVE_TARGET_WIRE_MAX : t[i];
    return brave_pack_u11(w, n < BRAVE_N_SERVOS ? n : BRAVE_N_SERVOS, out);
}

#ifdef __cplusplus
}
#endif
#endif
