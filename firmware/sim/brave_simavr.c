/* Hardware in the loop: run the compiled BRAVE firmware in simavr, its UART0 on a pty, and
 * measure the servo pulse widths from the simulated cycle counter.
 *
 *   brave_simavr ELF [--board uno|mega] [--fast] [--link PATH] [--eeprom FILE] [--trace]
 *                    [--slice-us N] [--rt-priority]
 *
 * stdout, line 1: the pty's own /dev/pts/N name (the fixed /tmp/simavr-uart0 link collides
 * between runs). --eeprom keeps the board's EEPROM (the calibration) in FILE: loaded at start,
 * saved at exit, as a real board keeps it across power cycles. With --trace, then one event per line, times in simulated nanoseconds:
 *   W <t_ns> <w0> ... <w6>        every 20 ms servo frame: the pulse width of each servo (ns)
 *   L <t_ns> <0|1>                the status LED (watchdog) changed
 *   R <t_ns> <wall_ns>            a frame delimiter (0x00) reached the AVR's UART
 *   T <t_ns> <wall_ns>            the AVR's UART sent a frame delimiter (a reply is complete)
 *   S <t_ns> <wall_ns>            once per simulated second: simulated vs wall time since start
 *   Z 0 <wall_ns>                 once, first: the CLOCK_MONOTONIC time at simulated time 0, so
 *                                 simulated t is wall time t0 + t (how the board keeps time)
 *   P <t_ns> <wall_ns> <i> <w_ns> servo i's pulse width changed to w_ns, read from the Timer1
 *                                 compare the firmware set (exact, no pin jitter); t_ns is when
 *                                 the pin first differs from the old pulse (its rise plus the
 *                                 shorter of the two widths); the first pulse of each servo too
 * (R, T and P: wall_ns is CLOCK_MONOTONIC, the host's own clock, to split a round trip up.)
 * Time runs throttled to real time (to within --slice-us, 50 us) unless --fast. --link makes a
 * symlink to the pty (a stable name that a restarted simulator takes over: an unplugged and
 * re-plugged board). --rt-priority runs it SCHED_FIFO (root only). SIGTERM or SIGINT ends it
 * with _exit(). The pty is the harness's own (openpty): the parts library's uart_pty, whose
 * uart_pty_stop() can hang on exit, is not used. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <sched.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <time.h>
#include <termios.h>
#include <unistd.h>

#include <avr_eeprom.h>
#include <avr_extint.h>
#include <avr_ioport.h>
#include <avr_uart.h>
#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_io.h>
#include <sim_time.h>

#define N_SERVOS 7

typedef struct { char port; uint8_t bit; } pin_t;
typedef struct {
    const char *name, *mmcu;
    pin_t servo[N_SERVOS]; /* Arduino pins 2..8 */
    pin_t led;             /* Arduino pin 13 */
    uint32_t eeprom_size;
} board_t;

static const board_t BOARDS[] = {
    {"uno", "atmega328p", {{'D', 2}, {'D', 3}, {'D', 4}, {'D', 5}, {'D', 6}, {'D', 7}, {'B', 0}}, {'B', 5}, 1024},
    {"mega", "atmega2560", {{'E', 4}, {'E', 5}, {'G', 5}, {'E', 3}, {'H', 3}, {'H', 4}, {'H', 5}}, {'B', 7}, 4096},
};

DEFINE_FIFO(uint16_t, uart_fifo); /* the accessors of the UART's input FIFO */

static avr_t *avr;
static int pty_fd = -1;          /* the pty's master side: the harness is the board's cable */
static char pty_name[64];
static avr_uart_t *uart0;
static avr_irq_t *uart0_in;
static volatile sig_atomic_t stop_requested = 0;
static int trace = 0;
static avr_cycle_count_t rise[N_SERVOS];
static uint64_t width_ns[N_SERVOS];
static int servo_index[N_SERVOS];
/* Pulse-width changes from the timer compare, not the pin: the pin's edges jitter by up to
 * ~10 us (a compare interrupt that another interrupt delays), one tenth of a degree is 1 us.
 * BraveServo's compare interrupt raises servo i's pin and then adds its width (plus TRIM_TICKS)
 * to OCR1A: that increment, in Timer1's 0.5 us ticks, is the width the firmware means. */
#define OCR1A_LOW 0x88           /* OCR1AL's data address on both boards */
#define OCR1A_HIGH 0x89
#define BRAVE_TRIM_TICKS 3       /* BraveServo.cpp's TRIM_TICKS */
static int rose_last = -1;       /* the servo whose pin just rose: the next OCR1A write times it */
static uint16_t ocr1a_last;      /* OCR1A as last written */
static uint64_t compare_ns[N_SERVOS]; /* the width each servo's compare was last set to (0: none) */

static uint64_t sim_ns(void) { return avr_cycles_to_nsec(avr, avr->cycle); }

static uint64_t wall_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

static void on_servo_pin(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    int i = *(int *)param;
    if (value) {
        rise[i] = avr->cycle;
        rose_last = i;
    } else if (rise[i]) {
        width_ns[i] = avr_cycles_to_nsec(avr, avr->cycle - rise[i]);
        rise[i] = 0;
        if (trace && i == N_SERVOS - 1) { /* the frame's last pulse: report them all */
            printf("W %llu", (unsigned long long)sim_ns());
            for (int k = 0; k < N_SERVOS; k++)
                printf(" %llu", (unsigned long long)width_ns[k]);
            printf("\n");
        }
    }
}

/* OCR1A written (its low byte commits the 16-bit value; the high byte is already in place).
 * Right after servo i's pin rose, the increment is servo i's pulse: a new width is reported
 * at the moment the pin's output first differs from the old pulse (rise + the shorter width). */
static void on_ocr1a_write(struct avr_t *a, avr_io_addr_t addr, uint8_t v, void *param) {
    (void)addr;
    (void)param;
    uint16_t ocr = (uint16_t)(v | ((uint16_t)a->data[OCR1A_HIGH] << 8));
    int i = rose_last;
    rose_last = -1;
    if (i >= 0 && trace) {
        uint16_t ticks = (uint16_t)(ocr - ocr1a_last);
        uint64_t w = ticks > BRAVE_TRIM_TICKS ? (uint64_t)(ticks - BRAVE_TRIM_TICKS) * 500ull : 0;
        uint64_t was = compare_ns[i];
        if (w != was) {
            uint64_t shorter = was && was < w ? was : w;
            uint64_t at = avr_cycles_to_nsec(a, rise[i]) + shorter;
            printf("P %llu %llu %d %llu\n", (unsigned long long)at, (unsigned long long)wall_ns(), i,
                   (unsigned long long)w);
            compare_ns[i] = w;
        }
    }
    ocr1a_last = ocr;
}

static void on_led(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    (void)param;
    if (trace)
        printf("L %llu %u\n", (unsigned long long)sim_ns(), value ? 1u : 0u);
}

static void on_uart_in(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    (void)param;
    if (trace && (value & 0xFF) == 0)
        printf("R %llu %llu\n", (unsigned long long)sim_ns(), (unsigned long long)wall_ns());
}

/* The pty is the harness's own (no parts-library thread): the simulation thread moves the bytes
 * both ways itself, so a request reaches the simulated UART without a thread hand-over or a poll
 * interval. The parts library's uart_pty looked at its output only every 500 us and handed input
 * over only on the UART's XON, which delayed requests by 0.4-1.1 ms.
 *
 * Time (real-time mode). The simulated board keeps the wall clock without waking at every slice:
 * - a byte from the host goes into the UART only when the simulation is at (or just past) the
 *   wall clock, never earlier in simulated time than it really came;
 * - while the UART is busy (request bytes in its FIFO, a reply owed, a frame half sent) the
 *   simulation may run up to LEAD_BUSY_NS ahead of the wall clock: what the AVR sends is held
 *   back and written to the pty when the wall clock reaches the simulated time it was sent at
 *   (a whole frame in one write as its delimiter goes out, as a USB serial adapter hands the
 *   host a burst), so the host sees every reply exactly when the real board would send it;
 * - otherwise it sleeps until the host writes, a held-back frame is due, or IDLE_NAP_NS have
 *   passed, and then catches up (the AVR idles between interrupts, so simulated time runs ~20x
 *   faster than real time when free).
 * Each round trip then needs about two wake-ups instead of one every slice: on a busy host each
 * wake-up can come late. A partial frame (garbage, a reset) goes out 1 ms after its last byte. */
#define LEAD_BUSY_NS 5000000ull
#define IDLE_NAP_NS 1000000ull
#define NO_REPLY_NS 20000000ull /* a request answered by nothing (garbage): busy no longer */

static int realtime = 1;
static uint8_t out_buf[512]; /* the frame the AVR is sending */
static size_t out_len = 0;
static uint64_t out_last_ns = 0;
static uint8_t held[4096];   /* frames sent, not yet due on the wall clock */
static size_t held_len = 0;
static struct { size_t end; uint64_t sim_ns; int complete; } held_frames[64];
static int held_n = 0;
static uint64_t reply_owed_since = 0; /* sim ns + 1 of the last request delimiter fed in, 0: none */

static void write_pty(const uint8_t *data, size_t n) {
    size_t done = 0;
    struct pollfd pfd = {pty_fd, POLLOUT, 0};
    if (poll(&pfd, 1, 0) != 1 || !(pfd.revents & POLLOUT))
        return; /* the pty is full (nobody reading): drop, never block the simulation */
    while (done < n) {
        ssize_t w = write(pty_fd, data + done, n - done);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0)
            break; /* nobody reading and the pty full: drop, as a line with no listener does */
        done += (size_t)w;
    }
}

/* Write every held frame whose simulated time the wall clock has reached (all with `all`). */
static void release_held(uint64_t wall_now_ns_since_t0, int all) {
    int k = 0;
    while (k < held_n && (all || held_frames[k].sim_ns <= wall_now_ns_since_t0))
        k++;
    if (k == 0)
        return;
    size_t end = held_frames[k - 1].end;
    write_pty(held, end);
    for (int i = 0; i < k; i++)
        if (trace && held_frames[i].complete)
            printf("T %llu %llu\n", (unsigned long long)held_frames[i].sim_ns, (unsigned long long)wall_ns());
    memmove(held, held + end, held_len - end);
    held_len -= end;
    for (int i = k; i < held_n; i++) {
        held_frames[i - k] = held_frames[i];
        held_frames[i - k].end -= end;
    }
    held_n -= k;
}

static void hold_frame(int complete) {
    if (held_n == (int)(sizeof held_frames / sizeof held_frames[0]) || held_len + out_len > sizeof held)
        release_held(0, 1); /* nobody is keeping up: out with it all */
    memcpy(held + held_len, out_buf, out_len);
    held_len += out_len;
    held_frames[held_n].end = held_len;
    /* simavr hands a byte out when the firmware writes it to UDR; on the line its last bit
     * leaves one frame time later (a real AVR writes UDR a byte ahead, double-buffered): the
     * host gets the frame then, not earlier */
    held_frames[held_n].sim_ns = sim_ns() + (complete ? avr_cycles_to_nsec(avr, uart0->cycles_per_byte) : 0);
    held_frames[held_n].complete = complete;
    held_n++;
    out_len = 0;
    if (!realtime)
        release_held(0, 1);
}

static void on_uart_out(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    (void)param;
    out_buf[out_len++] = (uint8_t)value;
    out_last_ns = sim_ns();
    if ((value & 0xFF) == 0) {
        reply_owed_since = 0;
        hold_frame(1);
    } else if (out_len == sizeof out_buf) {
        hold_frame(0);
    }
}

static avr_uart_t *find_uart0(void) {
    for (avr_io_t *io = avr->io_port; io; io = io->next)
        if (io->kind && !strcmp(io->kind, "uart") && ((avr_uart_t *)io)->name == '0')
            return (avr_uart_t *)io;
    return NULL;
}

/* Host -> AVR: what the pty holds, as far as the UART's input FIFO has room (the rest waits in
 * the pty, as bytes wait in a USB adapter). The UART then delivers them at the baud rate. A UART
 * whose receiver is off drops them, as a real one does. Returns the room left. */
static unsigned pump_input(void) {
    unsigned room = uart_fifo_get_write_size(&uart0->input);
    if (room == 0)
        return 0;
    uint8_t buf[64];
    ssize_t n = read(pty_fd, buf, room < sizeof buf ? room : sizeof buf);
    for (ssize_t k = 0; k < n; k++) {
        avr_raise_irq(uart0_in, buf[k]);
        if (buf[k] == 0)
            reply_owed_since = sim_ns() + 1;
    }
    return n > 0 ? room - (unsigned)n : room;
}

/* simavr 1.6 times every UART frame with a parity bit, even with parity off (its word size is
 * start + data + 1 + stop): at 8N1 a byte took 11 bit times, 94 us at 117647 baud, where the
 * real line takes 10 (85 us), so the simulated wire was 10 % slower than the board's. The frame
 * time is set again from the UART's own registers (parity only when UPM is set) whenever they
 * change it. */
static void fix_uart_frame_time(void) {
    static const uint8_t data_bits[8] = {5, 6, 7, 8, 8, 8, 8, 9};
    uint32_t ubrr = avr_regbit_get(avr, uart0->ubrrl) | ((uint32_t)avr_regbit_get(avr, uart0->ubrrh) << 8);
    uint8_t bits = 1 + data_bits[avr_regbit_get(avr, uart0->ucsz) | (avr_regbit_get(avr, uart0->ucsz2) << 2)] +
                   ((avr->data[uart0->r_ucsrc] & 0x30) ? 1 : 0) + 1 + avr_regbit_get(avr, uart0->usbs);
    avr_cycle_count_t per_bit = (avr_cycle_count_t)(ubrr + 1) * (avr_regbit_get(avr, uart0->u2x) ? 8 : 16);
    if (uart0->cycles_per_byte != per_bit * bits)
        uart0->cycles_per_byte = per_bit * bits;
}

static int open_pty(void) {
    int slave;
    if (openpty(&pty_fd, &slave, pty_name, NULL, NULL) < 0)
        return -1;
    struct termios tio;
    tcgetattr(pty_fd, &tio);
    cfmakeraw(&tio);
    tcsetattr(pty_fd, TCSANOW, &tio);
    fcntl(pty_fd, F_SETFL, fcntl(pty_fd, F_GETFL) | O_NONBLOCK);
    /* The slave stays open here too (never used): with no host attached the master would
     * otherwise report a hang-up at every poll; a host that opens the port flushes what waited. */
    (void)slave;
    return 0;
}

static int uart_busy(uint64_t s) {
    if (reply_owed_since && s - (reply_owed_since - 1) > NO_REPLY_NS)
        reply_owed_since = 0;
    return !uart_fifo_isempty(&uart0->input) || reply_owed_since || out_len;
}

/* Sleep until the wall clock reaches t0 + until_ns, or the host writes; 1 if it wrote. */
static int sleep_until(uint64_t t0, uint64_t until_ns) {
    uint64_t now = wall_ns(), target = t0 + until_ns;
    if (now >= target)
        return 0;
    uint64_t left = target - now;
    struct timespec to = {(time_t)(left / 1000000000ull), (long)(left % 1000000000ull)};
    struct pollfd pfd = {pty_fd, POLLIN, 0};
    int room = uart_fifo_get_write_size(&uart0->input) > 0;
    int r = ppoll(&pfd, room ? 1 : 0, &to, NULL); /* FIFO full: the bytes wait, no busy loop */
    if (r > 0 && (pfd.revents & ~POLLIN)) {          /* cannot happen with the slave held open */
        struct timespec ts = {(time_t)(target / 1000000000ull), (long)(target % 1000000000ull)};
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
        return 0;
    }
    return r > 0;
}

/* A synchronisation point in real-time mode (see "Time" above). */
static void keep_time(uint64_t t0) {
    for (;;) {
        uint64_t s = sim_ns(), now = wall_ns() - t0;
        release_held(now, 0);
        if (s < now)
            return;                   /* behind the wall clock: catch up; input waits in the pty */
        pump_input();                 /* at or past the wall clock: the host's bytes go in now */
        uint64_t until;
        if (uart_busy(s)) {
            if (s <= now + LEAD_BUSY_NS)
                return;               /* run ahead; what the AVR sends is held until it is due */
            until = s - LEAD_BUSY_NS;
        } else {
            until = s + IDLE_NAP_NS;
        }
        if (held_n && held_frames[0].sim_ns < until)
            until = held_frames[0].sim_ns;
        sleep_until(t0, until);
    }
}

/* A sleeping AVR (the firmware idles between interrupts) costs no host time: simavr jumps to
 * the next cycle timer. This one, every slice, bounds each jump so the harness still looks at
 * the pty and the wall clock every slice. simavr's own sleep callback (a usleep toward wall time)
 * is replaced: the harness does the throttling. */
static avr_cycle_count_t on_slice(struct avr_t *a, avr_cycle_count_t when, void *param) {
    (void)a;
    return when + *(avr_cycle_count_t *)param;
}

static void sleep_nothing(struct avr_t *a, avr_cycle_count_t how_long) {
    (void)a;
    (void)how_long;
}

static void on_signal(int sig) {
    (void)sig;
    stop_requested = 1;
}

/* The EEPROM module itself (the AVR_IOCTL_EEPROM_* ioctls do not reach it through
 * avr_ioctl in this simavr: an earlier module answers them first). */
static avr_eeprom_t *find_eeprom(void) {
    for (avr_io_t *io = avr->io_port; io; io = io->next)
        if (io->kind && !strcmp(io->kind, "eeprom"))
            return (avr_eeprom_t *)io;
    return NULL;
}

static int eeprom_io(const char *path, uint32_t size, int save) {
    static uint8_t image[4096];
    avr_eeprom_t *ee = find_eeprom();
    if (!ee || ee->size < size || size > sizeof image) return -1;
    if (save) {
        memcpy(image, ee->eeprom, size);
        char tmp[4200];
        snprintf(tmp, sizeof tmp, "%s.tmp", path);
        FILE *f = fopen(tmp, "wb");
        if (!f) return -1;
        size_t n = fwrite(image, 1, size, f);
        fclose(f);
        return n == size ? rename(tmp, path) : -1;
    }
    FILE *f = fopen(path, "rb");
    if (!f) return 0; /* first run: a blank (0xFF) EEPROM, as from the factory */
    memset(image, 0xFF, sizeof image);
    size_t n = fread(image, 1, size, f);
    fclose(f);
    (void)n;
    memcpy(ee->eeprom, image, size);
    return 0;
}

static void usage(void) {
    fprintf(stderr, "usage: brave_simavr ELF [--board uno|mega] [--fast] [--link PATH] [--eeprom FILE] "
                    "[--trace] [--slice-us N] [--rt-priority]\n");
    exit(2);
}

int main(int argc, char **argv) {
    const char *elf = NULL, *link_path = NULL, *board_name = "mega", *eeprom_path = NULL;
    int rt_priority = 0;
    unsigned slice_us = 50;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--board") && i + 1 < argc) board_name = argv[++i];
        else if (!strcmp(argv[i], "--fast")) realtime = 0;
        else if (!strcmp(argv[i], "--link") && i + 1 < argc) link_path = argv[++i];
        else if (!strcmp(argv[i], "--eeprom") && i + 1 < argc) eeprom_path = argv[++i];
        else if (!strcmp(argv[i], "--trace")) trace = 1;
        else if (!strcmp(argv[i], "--slice-us") && i + 1 < argc) slice_us = (unsigned)atoi(argv[++i]);
        else if (!strcmp(argv[i], "--rt-priority")) rt_priority = 1;
        else if (argv[i][0] == '-') usage();
        else elf = argv[i];
    }
    if (!elf || slice_us == 0) usage();
    const board_t *board = NULL;
    for (size_t i = 0; i < sizeof BOARDS / sizeof BOARDS[0]; i++)
        if (!strcmp(BOARDS[i].name, board_name)) board = &BOARDS[i];
    if (!board) usage();

    /* simavr's own chatter goes to stdout: send it to stderr until our first line is out. */
    fflush(stdout);
    int real_stdout = dup(STDOUT_FILENO);
    dup2(STDERR_FILENO, STDOUT_FILENO);

    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(elf, &fw) != 0) {
        fprintf(stderr, "brave_simavr: cannot read firmware %s\n", elf);
        return 1;
    }
    strncpy(fw.mmcu, board->mmcu, sizeof fw.mmcu - 1);
    fw.frequency = 16000000;
    avr = avr_make_mcu_by_name(fw.mmcu);
    if (!avr) {
        fprintf(stderr, "brave_simavr: simavr has no core %s\n", fw.mmcu);
        return 1;
    }
    avr_init(avr);
    avr->log = LOG_ERROR;
    avr_load_firmware(avr, &fw);
    if (eeprom_path && eeprom_io(eeprom_path, board->eeprom_size, 0) != 0) {
        fprintf(stderr, "brave_simavr: cannot load EEPROM from %s\n", eeprom_path);
        return 1;
    }
    /* Without this simavr re-polls a low external-interrupt pin every cycle: several times slower. */
    for (int i = 0; i < EXTINT_COUNT; i++)
        avr_extint_set_strict_lvl_trig(avr, (uint8_t)i, 0);

    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);

    uart0 = find_uart0();
    uart0_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    if (!uart0 || !uart0_in || open_pty() != 0) {
        fprintf(stderr, "brave_simavr: cannot set up UART0 on a pty: %s\n", strerror(errno));
        return 1;
    }
    avr_irq_register_notify(uart0_in, on_uart_in, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_uart_out, NULL);

    for (int i = 0; i < N_SERVOS; i++) {
        servo_index[i] = i;
        avr_irq_t *irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(board->servo[i].port), board->servo[i].bit);
        avr_irq_register_notify(irq, on_servo_pin, &servo_index[i]);
    }
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(board->led.port), board->led.bit),
                            on_led, NULL);
    if (trace)
        avr_register_io_write(avr, OCR1A_LOW, on_ocr1a_write, NULL);

    if (link_path) {
        unlink(link_path);
        if (symlink(pty_name, link_path) != 0) {
            fprintf(stderr, "brave_simavr: cannot link %s: %s\n", link_path, strerror(errno));
            return 1;
        }
    }

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    /* Wake-ups at the deadline, not up to 50 us later (the default timer slack). */
    prctl(PR_SET_TIMERSLACK, 1000UL, 0, 0, 0);
    /* A real board has a CPU of its own; the simulated one shares the host's. With
     * --rt-priority it runs SCHED_FIFO (it sleeps ~90 % of the time in real-time mode), so a
     * busy host does not delay the simulated board, only the host side of the round trip. */
    if (rt_priority) {
        struct sched_param sp = {.sched_priority = 10};
        if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
            fprintf(stderr, "brave_simavr: --rt-priority: %s (running at normal priority)\n", strerror(errno));
    }

    fflush(stdout);
    dup2(real_stdout, STDOUT_FILENO);
    close(real_stdout);
    printf("%s\n", pty_name);
    fflush(stdout);

    const uint64_t t0 = wall_ns();
    if (trace)
        printf("Z 0 %llu\n", (unsigned long long)t0);
    avr_cycle_count_t slice = avr_usec_to_cycles(avr, slice_us);
    avr->sleep = sleep_nothing;
    avr_cycle_timer_register(avr, slice, on_slice, &slice);
    avr_cycle_count_t next_sync = avr->cycle + slice;
    uint64_t next_report_ns = 1000000000ull, next_flush_ns = 0;
    int state = cpu_Running;
    while (!stop_requested && state != cpu_Done && state != cpu_Crashed) {
        state = avr_run(avr);
        if (avr->cycle < next_sync)
            continue;
        next_sync = avr->cycle + slice;
        fix_uart_frame_time();
        uint64_t s = sim_ns();
        if (out_len && s - out_last_ns >= 1000000ull)
            hold_frame(0);            /* a partial frame, 1 ms after its last byte */
        if (realtime)
            keep_time(t0);
        else
            pump_input();
        if (trace && s >= next_report_ns) {
            printf("S %llu %llu\n", (unsigned long long)s, (unsigned long long)(wall_ns() - t0));
            next_report_ns += 1000000000ull;
        }
        /* Trace lines go out in batches every 10 ms of simulated time, not at every slice: a
         * reader in the host's process then wakes ~100 times a second, not at every request
         * and reply, and stays off the host's round trip. */
        if (trace && s >= next_flush_ns) {
            fflush(stdout);
            next_flush_ns = s + 10000000ull;
        }
    }
    release_held(0, 1);
    if (link_path)
        unlink(link_path);
    if (eeprom_path && eeprom_io(eeprom_path, board->eeprom_size, 1) != 0)
        fprintf(stderr, "brave_simavr: cannot save EEPROM to %s\n", eeprom_path);
    fflush(stdout);
    if (state == cpu_Crashed)
        fprintf(stderr, "brave_simavr: the firmware crashed at %llu ns\n", (unsigned long long)sim_ns());
    _exit(state == cpu_Crashed ? 1 : 0);
}
