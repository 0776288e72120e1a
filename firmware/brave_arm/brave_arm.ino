/* BRAVE arm firmware: base, elbow and five finger servos driven over the BRAVE wire protocol
 * (firmware/PROTOCOL.md). All decisions live in core/brave_arm.c; this sketch moves bytes,
 * time, pulse widths, the status LED and the EEPROM calibration. */
#include <Arduino.h>
#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>

#include "BraveServo.h"
#include "brave_arm.h"

#if defined(ARDUINO_AVR_MEGA2560)
#define BRAVE_BOARD BRAVE_BOARD_MEGA
#else
#define BRAVE_BOARD BRAVE_BOARD_UNO
#endif

/* Servo pins in JOINTS order: base, elbow, thumb, index, middle, ring, little. */
static const uint8_t SERVO_PINS[BRAVE_N_SERVOS] = {2, 3, 4, 5, 6, 7, 8};
static const uint8_t STATUS_LED = LED_BUILTIN; /* lit while the watchdog holds or parks */
static const uint16_t CAL_EEPROM_ADDR = 0;

static brave_arm_t arm;
static BraveServo servos[BRAVE_N_SERVOS];
static uint8_t led_on = 0;
static int16_t written[BRAVE_N_SERVOS]; /* angle + offset last turned into a pulse */

/* Answer every complete request that has arrived: called between the slow steps too, so a
 * reply never waits for a whole servo frame's pulse computations. */
static void serve_requests() {
    static uint8_t reply[BRAVE_MAX_FRAME];
    uint32_t now = millis();
    while (Serial.available() > 0) {
        size_t n = brave_arm_feed(&arm, (uint8_t)Serial.read(), now, reply);
        if (n)
            Serial.write(reply, n);
    }
}

static void apply_outputs() {
    /* The 32-bit division of a pulse computation costs ~40 us on the AVR: only redo changed
     * servos, and answer requests between them, so a request is answered without delay. */
    for (uint8_t i = 0; i < BRAVE_N_SERVOS; i++) {
        int16_t angle = arm.applied[i] + arm.cal[i].offset;
        if (angle != written[i]) {
            servos[i].writeHalfMicroseconds(brave_arm_pulse_half_us(&arm, i));
            written[i] = angle;
            serve_requests();
        }
    }
    uint8_t want = (arm.flags & BRAVE_FLAG_WATCHDOG) ? 1 : 0;
    if (want != led_on) {
        digitalWrite(STATUS_LED, want ? HIGH : LOW);
        led_on = want;
    }
}

/* Nothing to do until the next interrupt (a received byte, the 1 ms tick, a servo edge, a
 * transmitted byte): idle sleep, every peripheral keeps running. The check and the sleep are
 * atomic (the instruction after sei always runs), so a byte that arrives during the check wakes
 * the CPU at once instead of waiting for the next tick. On the real board this only saves
 * power; in the simulator a sleeping CPU costs no host time, so the simulated board runs many
 * times faster than real time and keeps up with the wall clock on a busy host. */
static void idle_until_interrupt() {
    set_sleep_mode(SLEEP_MODE_IDLE);
    cli();
    if (Serial.available() == 0) {
        sleep_enable();
        sei();
        sleep_cpu();
        sleep_disable();
    }
    sei();
}

/* The Arduino core starts Timers 2 (and 3..5 on the Mega) for analogWrite, which this sketch
 * never uses (Timer0 keeps millis, Timer1 the servo pulses): stopped, they neither draw power nor,
 * in the simulator, wake the simulated CPU every few cycles. */
static void stop_unused_timers() {
    TCCR2B = 0;
#if defined(TCCR3B)
    TCCR3B = 0;
#endif
#if defined(TCCR4B)
    TCCR4B = 0;
#endif
#if defined(TCCR5B)
    TCCR5B = 0;
#endif
}

void setup() {
    stop_unused_timers();
    uint8_t image[BRAVE_CAL_IMAGE_SIZE];
    eeprom_read_block(image, (const void *)CAL_EEPROM_ADDR, sizeof image);
    brave_arm_init(&arm, BRAVE_BOARD, image, millis());
    pinMode(STATUS_LED, OUTPUT);
    digitalWrite(STATUS_LED, LOW);
    for (uint8_t i = 0; i < BRAVE_N_SERVOS; i++) {
        servos[i].attach(SERVO_PINS[i], BRAVE_PULSE_MIN_US, BRAVE_PULSE_MAX_US);
        servos[i].writeHalfMicroseconds(brave_arm_pulse_half_us(&arm, i));
        written[i] = arm.applied[i] + arm.cal[i].offset;
    }
    Serial.begin(115200);
}

void loop() {
    serve_requests();
    brave_arm_tick(&arm, millis());
    serve_requests();
    apply_outputs();
    if (arm.cal_dirty) {
        uint8_t image[BRAVE_CAL_IMAGE_SIZE];
        brave_cal_to_image(arm.cal, image);
        eeprom_update_block(image, (void *)CAL_EEPROM_ADDR, sizeof image);
        arm.cal_dirty = 0;
    }
    idle_until_interrupt();
}
