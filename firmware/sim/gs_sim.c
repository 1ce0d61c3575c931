/* gs_sim: the real gripsense AVR image in simavr, driven line by line (lock-step) or behind a pty (people).

   gs_sim [--eeprom FILE] [--pty] [--adc C0,...,C8] [--exact-line-rate] ELF

   --exact-line-rate: the UART moves bytes at the rate UBRR0 and U2X0 give (1 Mbaud), not at simavr 1.6's
   (which reads U2X0 only when UBRR0L is written: half the rate for this firmware).

   Lock-step commands on stdin (every answer ends with "."), times in simulated microseconds:
     run US              advance; then "tx HEX" (UART bytes sent meanwhile), "pulse RISE_US WIDTH_NS" per
                         servo pulse completed, "time US"
     adc CH COUNT        channel CH (0-7 FSRs, 8 pressure) converts to COUNT from now on
     adcs C0 ... C8      all nine
     rx HEX              bytes into the UART receiver (paced by the simulated line, XON/XOFF respected)
     adcq FIRST N C0..C8 ...  queue N ADC rows: round FIRST takes the first (a round = one sample; it starts
                         when A0's conversion starts), the last row holds afterwards
     rxat ROUND HEX      inject bytes into the UART when round ROUND starts (so a request lands
                         between samples ROUND-1 and ROUND)
     round               "round R": rounds started since power-up or the last reset
     reset               pulse the reset pin
     pc ADDR             jump the CPU to a byte address with interrupts on (fault injection: a hung main loop)
     stats               "stats CYCLES ISR_CYCLES BUSY_CYCLES ROUNDS CONVERSIONS TX_BYTES MAX_PASS_CYCLES
                         EEPROM_WRITES EEPROM_CHANGED BAUD GARBLED ADC_LATE_CYCLES UART_OVERRUNS MAX_PASS_ROUND" (the longest main-loop
                         pass since the last stats; EEPROM bytes programmed and of those changed; the
                         line rate UBRR0/U2X0 give; bytes garbled by a wrong rate; cycles the chip's
                         ADC took beyond simavr's; bytes the chip's receiver lost to a late read;
                         the sample round in which the longest pass ended)
     rxfe HEX            bytes into the UART, each with a framing error (a break, noise on the line)
     hold US             interrupts held off for US (as a long critical section would), then as before
     stall US ADDR       the main loop stops for US (the CPU loops at byte address ADDR, interrupts
                         still served), then goes on where it was: a long main-loop pass
     eeprom_save         write the EEPROM to the --eeprom file now
     profile [on]        "on": count cycles per instruction address; then "prof ADDR CYCLES" lines
   --pty: prints the pty's path on the first line, then runs in real time until killed or EOF on stdin. */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "sim_board.h"

#define EEPROM_SIZE 4096

static struct sim_board board;
static const char *eeprom_path;
static volatile sig_atomic_t stop;

static void on_signal(int sig)
{
    (void)sig;
    stop = 1;
}

static void eeprom_load(void)
{
    uint8_t buf[EEPROM_SIZE];
    FILE *f = eeprom_path ? fopen(eeprom_path, "rb") : NULL;
    if (!f)
        return;
    size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    if (n == sizeof buf)
        sim_board_eeprom(&board, buf, sizeof buf, 1);
}

static void eeprom_save(void)
{
    uint8_t buf[EEPROM_SIZE];
    if (!eeprom_path)
        return;
    sim_board_eeprom(&board, buf, sizeof buf, 0);
    FILE *f = fopen(eeprom_path, "wb");
    if (!f) {
        fprintf(stderr, "gs_sim: cannot write %s: %s\n", eeprom_path, strerror(errno));
        return;
    }
    fwrite(buf, 1, sizeof buf, f);
    fclose(f);
}

static int unhex(const char *s, uint8_t *out, int cap)
{
    int n = 0;
    size_t len = s ? strlen(s) : 0;
    for (size_t i = 0; i + 1 < len + 1 && i < len; i += 2) {
        unsigned v;
        if (n >= cap || sscanf(s + i, "%2x", &v) != 1)
            return -1;
        out[n++] = (uint8_t)v;
    }
    return n;
}

static void report(void)
{
    if (board.tx_len) {
        printf("tx ");
        for (uint32_t i = 0; i < board.tx_len; i++)
            printf("%02x", board.tx[i]);
        printf("\n");
        board.tx_len = 0;
    }
    for (uint32_t i = 0; i < board.npulses; i++)
        printf("pulse %llu %u\n", (unsigned long long)board.pulses[i].rise_us, board.pulses[i].width_ns);
    board.npulses = 0;
    printf("time %llu\n", (unsigned long long)sim_board_time_us(&board));
}

static int lockstep(void)
{
    static char line[1 << 24];
    static uint8_t buf[1 << 17];
    while (fgets(line, sizeof line, stdin)) {
        char *save = NULL;
        char *cmd = strtok_r(line, " \t\r\n", &save);
        if (!cmd)
            continue;
        if (!strcmp(cmd, "run")) {
            char *a = strtok_r(NULL, " \t\r\n", &save);
            sim_board_run_us(&board, a ? strtoull(a, NULL, 0) : 1000);
            if (board.state == cpu_Crashed)
                printf("crashed\n");
            report();
        } else if (!strcmp(cmd, "adc")) {
            char *ch = strtok_r(NULL, " \t\r\n", &save), *v = strtok_r(NULL, " \t\r\n", &save);
            long c = ch ? strtol(ch, NULL, 0) : -1;
            if (c >= 0 && c < SIM_ADC_CHANNELS && v)
                board.adc_counts[c] = (uint16_t)strtol(v, NULL, 0);
            else
                printf("error adc needs CH 0-8 and COUNT\n");
        } else if (!strcmp(cmd, "adcs")) {
            for (int c = 0; c < SIM_ADC_CHANNELS; c++) {
                char *v = strtok_r(NULL, " \t\r\n", &save);
                if (v)
                    board.adc_counts[c] = (uint16_t)strtol(v, NULL, 0);
            }
        } else if (!strcmp(cmd, "rx") || !strcmp(cmd, "rxfe")) {
            /* rxfe: the same bytes, each with a framing error (a break, a wrong baud rate) */
            int n = unhex(strtok_r(NULL, " \t\r\n", &save), buf, sizeof buf);
            if (n < 0)
                printf("error bad hex\n");
            else if (cmd[2])
                sim_board_rx_framing_error(&board, buf, (uint32_t)n);
            else
                sim_board_rx(&board, buf, (uint32_t)n);
        } else if (!strcmp(cmd, "hold")) {
            char *us = strtok_r(NULL, " \t\r\n", &save);
            board.hold_until = board.avr->cycle + (us ? strtoull(us, NULL, 0) : 0) * 16;
            sim_board_run_us(&board, us ? strtoull(us, NULL, 0) : 0);
            report();
        } else if (!strcmp(cmd, "stall")) {
            char *us = strtok_r(NULL, " \t\r\n", &save), *a = strtok_r(NULL, " \t\r\n", &save);
            if (!us || !a)
                printf("error stall needs US and ADDR\n");
            else
                sim_board_stall(&board, strtoull(us, NULL, 0), (avr_flashaddr_t)strtoul(a, NULL, 0));
            report();
        } else if (!strcmp(cmd, "adcq")) {
            char *f = strtok_r(NULL, " \t\r\n", &save), *nn = strtok_r(NULL, " \t\r\n", &save);
            uint64_t first = f ? strtoull(f, NULL, 0) : 0;
            long n = nn ? strtol(nn, NULL, 0) : 0;
            uint16_t *rows = calloc((size_t)(n > 0 ? n : 1) * SIM_ADC_CHANNELS, sizeof *rows);
            for (long i = 0; i < n * SIM_ADC_CHANNELS; i++) {
                char *v = strtok_r(NULL, " \t\r\n", &save);
                rows[i] = v ? (uint16_t)strtol(v, NULL, 0) : 0;
            }
            if (n > 0)
                sim_board_queue_rows(&board, first, rows, (uint32_t)n);
            free(rows);
        } else if (!strcmp(cmd, "rxat")) {
            char *r = strtok_r(NULL, " \t\r\n", &save);
            int n = unhex(strtok_r(NULL, " \t\r\n", &save), buf, sizeof buf);
            if (n < 0 || !r)
                printf("error rxat needs ROUND and HEX\n");
            else
                sim_board_schedule_rx(&board, strtoull(r, NULL, 0), buf, (uint32_t)n);
        } else if (!strcmp(cmd, "round")) {
            printf("round %llu\n", (unsigned long long)board.round);
        } else if (!strcmp(cmd, "reset")) {
            sim_board_reset(&board);
        } else if (!strcmp(cmd, "pc")) {
            char *a = strtok_r(NULL, " \t\r\n", &save);
            board.avr->pc = a ? (avr_flashaddr_t)strtoul(a, NULL, 0) : 0;
            /* a hung main loop runs with interrupts on: a jump that lands while an ISR or a cli()
               section runs would otherwise keep I = 0, and the watchdog's interrupt-then-reset mode
               never resets (its interrupt is never taken) */
            board.avr->sreg[S_I] = 1;
        } else if (!strcmp(cmd, "stats")) {
            printf("stats %llu %llu %llu %llu %llu %llu %llu %llu %llu %u %llu %llu %llu %llu\n",
                   (unsigned long long)board.cycles_total, (unsigned long long)board.cycles_isr,
                   (unsigned long long)board.cycles_busy, (unsigned long long)board.adc_rounds,
                   (unsigned long long)board.conversions, (unsigned long long)board.tx_total,
                   (unsigned long long)board.busy_max, (unsigned long long)board.eeprom_writes,
                   (unsigned long long)board.eeprom_changed, sim_silicon_baud(&board),
                   (unsigned long long)board.uart_garbled, (unsigned long long)board.adc_late_cycles,
                   (unsigned long long)board.uart_overruns, (unsigned long long)board.busy_max_round);
            board.busy_max = 0;
        } else if (!strcmp(cmd, "profile")) {
            /* "profile on" starts counting cycles per instruction address; "profile" prints and clears */
            char *a = strtok_r(NULL, " \t\r\n", &save);
            if (a && !strcmp(a, "on")) {
                if (!board.profile)
                    board.profile = calloc(0x20000, sizeof *board.profile);
            } else if (board.profile) {
                for (uint32_t i = 0; i < 0x20000; i++)
                    if (board.profile[i])
                        printf("prof %u %u\n", i * 2, board.profile[i]);
                memset(board.profile, 0, 0x20000 * sizeof *board.profile);
            }
        } else if (!strcmp(cmd, "eeprom_save")) {
            eeprom_save();
        } else {
            printf("error unknown command %s\n", cmd);
        }
        printf(".\n");
        fflush(stdout);
    }
    eeprom_save();
    return 0;
}

static uint64_t now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

static int pty_mode(void)
{
    int master, slave;
    char name[256];
    if (openpty(&master, &slave, name, NULL, NULL) < 0) {
        fprintf(stderr, "gs_sim: openpty failed: %s\n", strerror(errno));
        return 1;
    }
    struct termios tio;
    tcgetattr(slave, &tio);
    cfmakeraw(&tio);
    tcsetattr(slave, TCSANOW, &tio);
    fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
    printf("%s\n", name);
    fflush(stdout);
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    uint64_t start = now_us(), sim_start = sim_board_time_us(&board);
    uint8_t buf[4096];
    while (!stop) {
        ssize_t n = read(master, buf, sizeof buf);
        if (n > 0)
            sim_board_rx(&board, buf, (uint32_t)n);
        sim_board_run_us(&board, 1000);
        if (board.tx_len) {
            /* Nobody reading the pty must not stall the board: what does not fit is dropped. */
            ssize_t w = write(master, board.tx, board.tx_len);
            (void)w;
            board.tx_len = 0;
        }
        board.npulses = 0;
        /* Real time: the simulator runs about 4x faster than the chip, so wait for the wall clock. */
        uint64_t ahead = (sim_board_time_us(&board) - sim_start) - (now_us() - start);
        if ((int64_t)ahead > 2000)
            usleep((useconds_t)ahead);
        struct pollfd p = {.fd = STDIN_FILENO, .events = POLLIN};
        if (poll(&p, 1, 0) > 0 && (p.revents & (POLLHUP | POLLIN))) {
            char c;
            if (read(STDIN_FILENO, &c, 1) <= 0)
                break; /* our parent closed stdin: exit with it */
        }
    }
    eeprom_save();
    close(slave);
    close(master);
    return 0;
}

int main(int argc, char **argv)
{
    const char *elf = NULL, *adc = NULL;
    int pty = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--eeprom") && i + 1 < argc)
            eeprom_path = argv[++i];
        else if (!strcmp(argv[i], "--pty"))
            pty = 1;
        else if (!strcmp(argv[i], "--exact-line-rate"))
            board.exact_line_rate = 1;
        else if (!strcmp(argv[i], "--adc") && i + 1 < argc)
            adc = argv[++i];
        else if (argv[i][0] != '-')
            elf = argv[i];
        else {
            fprintf(stderr, "gs_sim: unknown option %s\n", argv[i]);
            return 2;
        }
    }
    if (!elf) {
        fprintf(stderr, "usage: gs_sim [--eeprom FILE] [--pty] [--adc C0,...,C8] firmware.elf\n");
        return 2;
    }
    if (sim_board_init(&board, elf) != 0)
        return 1;
    eeprom_load();
    if (adc) {
        char *copy = strdup(adc), *save = NULL;
        int c = 0;
        for (char *t = strtok_r(copy, ",", &save); t && c < SIM_ADC_CHANNELS; t = strtok_r(NULL, ",", &save))
            board.adc_counts[c++] = (uint16_t)strtol(t, NULL, 0);
        free(copy);
    }
    return pty ? pty_mode() : lockstep();
}
