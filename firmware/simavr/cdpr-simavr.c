/* cdpr-simavr: runs a cdpr firmware ELF on a simulated ATmega2560 (Arduino Mega 2560) at 16 MHz, with
 * USART0 (the host link) and USART1 (the servo bus) each bridged to a pseudo-terminal, and simulated
 * time throttled to wall time so that simulated servos on the other side of a pty see real timing.
 *
 * stdout carries only machine-readable lines, flushed as they are written:
 *   usart0 /dev/pts/N          once the bridge is up (the host link)
 *   usart1 /dev/pts/M          (or the tty given with --usart1)
 *   exit cycles=C sim_s=S wall_s=W realtime_ratio=R busy=B dropped0=D0 dropped1=D1 state=STATE fed0=F0 fed1=F1
 * (dropped: firmware output lost because nobody drained the tty; fed: tty bytes handed to the UART)
 * Everything else (errors, warnings, "slower than real time") goes to stderr.
 *
 * Exit status: 0 after SIGINT/SIGTERM or --seconds, 1 if the firmware crashed or halted (e.g. its
 * panic handler sleeping with interrupts off), 2 for bad arguments, a bad ELF or a tty that can't be
 * opened.
 *
 * Single-threaded on purpose: the simulation runs in slices of at most SLICE_US simulated
 * microseconds; between slices the ptys are serviced and, when simulated time is ahead of wall time,
 * the harness waits in poll() on them, so a byte arriving from the servo bus is injected within about
 * one slice of when it arrives.
 *
 * Input pacing: simavr's UART accepts whatever is raised on its INPUT IRQ into a 64-entry FIFO
 * (63 usable) at once and rejects bytes with DOR once it is full; it signals XOFF(1) when the FIFO
 * becomes full and XON only when it is found *empty* (on a UDRn read that empties it, on a UCSRnA
 * read, or when RXEN is set). Dumping a whole tty read into it (an SM30 SYNC_READ answer is 84 bytes)
 * therefore fills it, stops at XOFF, and waits for the next XON for the rest. So each bridge instead
 * feeds its UART one byte per frame time, from a cycle timer, as a wire would: the FIFO then holds at
 * most a byte or two whatever the firmware does (interrupt, polling, or reading only its RAM ring),
 * and a byte that finds it full (a firmware not reading at all) waits in the harness, never dropped
 * by simavr. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <simavr/avr_extint.h>
#include <simavr/avr_uart.h> /* also its FIFO type (fifo_declare.h) */
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_gdb.h>
#include <simavr/sim_io.h>
#include <simavr/sim_irq.h>

/* the accessors of simavr's UART input FIFO (the header declares only its type) */
DEFINE_FIFO(uint16_t, uart_fifo);

#define MCU "atmega2560"
#define F_CPU 16000000u
/* Longest stretch of simulated time run without looking at the ptys. A sleeping AVR would otherwise
 * jump straight to its next timer event (up to a Timer3 overflow, 4 ms), delaying input that long. */
#define SLICE_US 100u
#define SLICE_CYCLES ((avr_cycle_count_t)F_CPU / 1000000u * SLICE_US)
/* If the simulation falls this far behind wall time (a loaded host), forget the debt instead of
 * fast-forwarding to catch up: a burst of simulated time would look like a timing fault to the
 * servos on the bus. The final realtime_ratio still shows the loss. */
#define MAX_LAG_NS 20000000LL
/* At exit, how long to wait for clients to read the last output from our ptys. */
#define LINGER_NS 300000000LL
#define OUT_BUF 4096
#define IN_BUF 1024

typedef struct bridge {
	char name;             /* '0' or '1': simavr's UART name */
	int fd;                /* master side of our pty, or the tty given on the command line */
	int slave_fd;          /* kept open so the master never sees EIO/hang-up while no client is attached */
	char path[128];
	avr_t *avr;
	avr_uart_t *uart;      /* simavr's UART state: its input FIFO and its frame time */
	avr_irq_t *irq;        /* the UART's IRQ array: INPUT, OUTPUT, OUT_XON, OUT_XOFF */
	int xon;               /* receiver on and FIFO not full: simavr said XON and not XOFF(1) since */
	int pacing;            /* the byte-pacing cycle timer is registered */
	uint8_t in[IN_BUF];    /* read from the tty, not yet accepted by the UART: in[in_pos..in_len] */
	size_t in_len, in_pos;
	unsigned long long injected; /* bytes handed to the UART */
	uint8_t out[OUT_BUF];  /* written by the firmware, not yet written to the tty */
	size_t out_len;
	unsigned long long dropped; /* output bytes lost because nobody drained the tty */
} bridge_t;

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig) {
	(void)sig;
	stop_requested = 1;
}

static int64_t now_ns(void) {
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

/* --profile: the return address (byte address) of the innermost call from outside the leaf ranges
 * on the stack, or 0. Leaf routines (the float library, memcpy) push a few registers and call each
 * other, so the stack is scanned upwards for a 3-byte word address (the ATmega2560 pushes the high
 * byte first) outside the leaves whose preceding instruction is a CALL: a heuristic, which a pushed
 * register pair can fool now and then. */
static uint32_t caller_of(avr_t *avr, const uint32_t *lo, const uint32_t *hi, int n) {
	const uint32_t sp = avr->data[0x5d] | (avr->data[0x5e] << 8);
	for (uint32_t a = sp + 1; a + 2 <= avr->ramend && a < sp + 48; a++) {
		const uint32_t ret = ((uint32_t)avr->data[a] << 16 | (uint32_t)avr->data[a + 1] << 8 | avr->data[a + 2]) * 2u;
		if (ret < 4 || ret >= avr->flashend)
			continue;
		int inside = 0;
		for (int l = 0; l < n; l++)
			if (ret >= lo[l] && ret < hi[l])
				inside = 1;
		if (inside)
			continue;
		const uint16_t op = avr->flash[ret - 4] | (avr->flash[ret - 3] << 8);
		if ((op & 0xfe0e) == 0x940e) /* CALL k */
			return ret;
	}
	return 0;
}

static void usage(FILE *f, const char *argv0) {
	fprintf(f,
		"usage: %s [--usart1 TTY] [--seconds S] [--no-throttle] [--gdb PORT] [--profile FILE [--leaf LO:HI]...] [-v] FIRMWARE.elf\n"
		"  runs FIRMWARE.elf on a simulated " MCU " at 16 MHz; USART0 and USART1 each get a new pty\n"
		"  (printed on stdout as 'usart0 PATH' and 'usart1 PATH').\n"
		"  --usart1 TTY   bridge USART1 to this existing tty (e.g. the virtual servo bus's pty) instead\n"
		"  --seconds S    stop after S simulated seconds (default: run until SIGINT/SIGTERM)\n"
		"  --no-throttle  run as fast as the host allows instead of at wall-clock speed\n"
		"  --gdb PORT     wait for avr-gdb on this TCP port before running\n"
		"  --profile FILE at exit, write the cycles spent at each flash address to FILE ('pc cycles'\n"
		"                 lines, byte addresses in hex), and for each --leaf range the cycles spent\n"
		"                 in it by its caller's return address ('caller ADDR cycles')\n"
		"  --leaf LO:HI   a leaf routine (memcpy, memset: no frame of its own) whose time --profile\n"
		"                 charges to its caller too; hex byte addresses, HI exclusive; repeatable\n"
		"  -v             more simavr log output on stderr\n",
		argv0);
}

/* simavr calls this for every byte the firmware writes to UDRn. */
static void uart_out_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
	(void)irq;
	bridge_t *b = param;
	if (b->out_len < OUT_BUF)
		b->out[b->out_len++] = (uint8_t)value;
	else
		b->dropped++;
}

/* XON: the UART's receiver is on and its input FIFO is empty (raised on a UDRn read that empties it,
 * on every UCSRnA read that finds it so, and when RXEN gets set). */
static void uart_xon_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
	(void)irq;
	(void)value;
	((bridge_t *)param)->xon = 1;
}

/* XOFF with value 1: the FIFO is full (or the receiver got disabled); stop pushing. XOFF is a
 * filtered IRQ (notified on changes only); simavr raises XOFF(0) right before each XON. */
static void uart_xoff_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
	(void)irq;
	if (value)
		((bridge_t *)param)->xon = 0;
}

static int set_raw(int fd, const char *what) {
	struct termios t;
	if (tcgetattr(fd, &t) != 0) {
		fprintf(stderr, "cdpr-simavr: %s: not a terminal (%s)\n", what, strerror(errno));
		return -1;
	}
	cfmakeraw(&t);
	t.c_cc[VMIN] = 1;
	t.c_cc[VTIME] = 0;
	if (tcsetattr(fd, TCSANOW, &t) != 0) {
		fprintf(stderr, "cdpr-simavr: %s: cannot set raw mode (%s)\n", what, strerror(errno));
		return -1;
	}
	return 0;
}

static int set_nonblock(int fd) {
	int fl = fcntl(fd, F_GETFL);
	return fl < 0 ? -1 : fcntl(fd, F_SETFL, fl | O_NONBLOCK);
}

/* A new pty whose slave end is handed to the client; we keep the master. */
static int bridge_open_pty(bridge_t *b) {
	int master, slave;
	if (openpty(&master, &slave, b->path, NULL, NULL) != 0) {
		fprintf(stderr, "cdpr-simavr: usart%c: openpty failed (%s)\n", b->name, strerror(errno));
		return -1;
	}
	/* raw on the slave: no CR/LF translation, echo or signals in the line discipline, both ways */
	if (set_raw(slave, b->path) != 0 || set_nonblock(master) != 0)
		return -1;
	b->fd = master;
	b->slave_fd = slave;
	return 0;
}

/* An existing tty, e.g. the slave end of the virtual servo bus's pty. */
static int bridge_open_tty(bridge_t *b, const char *path) {
	snprintf(b->path, sizeof b->path, "%s", path);
	int fd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK);
	if (fd < 0) {
		fprintf(stderr, "cdpr-simavr: usart%c: cannot open %s (%s)\n", b->name, path, strerror(errno));
		return -1;
	}
	if (set_raw(fd, path) != 0)
		return -1;
	b->fd = fd;
	b->slave_fd = -1;
	return 0;
}

/* simavr's avr_uart_t for UART `name` (the FIFO and frame time are not exposed by any ioctl). */
static avr_uart_t *find_uart(avr_t *avr, char name) {
	for (avr_io_t *io = avr->io_port; io; io = io->next)
		if (io->kind && !strcmp(io->kind, "uart") && ((avr_uart_t *)io)->name == name)
			return (avr_uart_t *)io;
	return NULL;
}

/* The UART can take a byte now without rejecting it (DOR) or raising XOFF. */
static int uart_has_room(const bridge_t *b) {
	return b->xon && !uart_fifo_isfull(&b->uart->input);
}

/* One byte of tty input into the UART per frame time at the UART's programmed rate (simavr's own
 * cycles_per_byte, the pace at which its receiver raises RXC), while there is input and room. The
 * first byte goes in as soon as it is read (its frame "starts" then; simavr raises RXC one frame
 * later); back-to-back bytes follow one frame apart, like on the wire. */
static avr_cycle_count_t pace_timer(struct avr_t *avr, avr_cycle_count_t when, void *param) {
	(void)avr;
	bridge_t *b = param;
	if (b->in_pos < b->in_len && uart_has_room(b)) {
		avr_raise_irq(b->irq + UART_IRQ_INPUT, b->in[b->in_pos++]);
		b->injected++;
	}
	if (b->in_pos < b->in_len) /* more to send, or waiting for room: look again one frame later */
		return when + (b->uart->cycles_per_byte ? b->uart->cycles_per_byte : 1);
	b->pacing = 0;
	return 0;
}

static void bridge_kick(bridge_t *b) {
	if (b->pacing || b->in_pos == b->in_len)
		return;
	b->pacing = 1;
	/* now, i.e. at the next instruction boundary of the next avr_run() */
	avr_cycle_timer_register(b->avr, 1, pace_timer, b);
}

static int bridge_attach(bridge_t *b, avr_t *avr) {
	/* no console echo of UART output, and no usleep(1) on every poll of UCSRnA: the harness
	 * does its own pacing, and that sleep would make a polling firmware run far below real time */
	uint32_t flags = 0;
	avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS(b->name), &flags);
	flags &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
	avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS(b->name), &flags);

	b->avr = avr;
	b->uart = find_uart(avr, b->name);
	b->irq = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(b->name), UART_IRQ_INPUT);
	if (!b->uart || !b->irq) {
		fprintf(stderr, "cdpr-simavr: this libsimavr's " MCU " has no UART%c\n", b->name);
		return -1;
	}
	avr_irq_register_notify(b->irq + UART_IRQ_OUTPUT, uart_out_hook, b);
	avr_irq_register_notify(b->irq + UART_IRQ_OUT_XON, uart_xon_hook, b);
	avr_irq_register_notify(b->irq + UART_IRQ_OUT_XOFF, uart_xoff_hook, b);
	return 0;
}

/* Moves bytes both ways without blocking: firmware output to the tty, tty input into the harness's
 * queue, from which pace_timer feeds the UART at its baud rate. */
static void bridge_service(bridge_t *b) {
	if (b->out_len) {
		ssize_t n = write(b->fd, b->out, b->out_len);
		if (n > 0) {
			memmove(b->out, b->out + n, b->out_len - (size_t)n);
			b->out_len -= (size_t)n;
		} else if (n < 0 && errno != EAGAIN && errno != EINTR && errno != EIO) {
			fprintf(stderr, "cdpr-simavr: usart%c: write %s: %s\n", b->name, b->path, strerror(errno));
		}
		/* nobody reads the tty and its buffer is full: drop rather than stall the simulation */
		if (b->out_len == OUT_BUF) {
			b->dropped += b->out_len;
			b->out_len = 0;
		}
	}
	if (b->in_pos == b->in_len) {
		b->in_pos = b->in_len = 0;
	} else if (b->in_pos > IN_BUF / 2) {
		memmove(b->in, b->in + b->in_pos, b->in_len - b->in_pos);
		b->in_len -= b->in_pos;
		b->in_pos = 0;
	}
	if (b->in_len < IN_BUF) {
		ssize_t n = read(b->fd, b->in + b->in_len, IN_BUF - b->in_len);
		/* EIO: the other end of a given tty is closed for now; keep going and retry */
		if (n > 0)
			b->in_len += (size_t)n;
	}
	bridge_kick(b);
}

/* Bounds the simulated time a sleeping core may skip in one avr_run() to SLICE_CYCLES. */
static avr_cycle_count_t slice_timer(struct avr_t *avr, avr_cycle_count_t when, void *param) {
	(void)avr;
	(void)param;
	return when + SLICE_CYCLES;
}

/* simavr's default sleep callback usleep()s to pace a sleeping core; the main loop paces instead. */
static void no_sleep(struct avr_t *avr, avr_cycle_count_t how_long) {
	(void)avr;
	(void)how_long;
}

/* simavr logs warnings to stdout; keep stdout for our machine-readable lines. */
static int log_level = LOG_ERROR;
static void stderr_logger(struct avr_t *avr, const int level, const char *format, va_list ap) {
	(void)avr;
	if (level <= log_level)
		vfprintf(stderr, format, ap);
}

static int check_elf(const char *path) {
	unsigned char h[20];
	FILE *f = fopen(path, "rb");
	if (!f) {
		fprintf(stderr, "cdpr-simavr: cannot open firmware ELF %s (%s)\n", path, strerror(errno));
		return -1;
	}
	size_t n = fread(h, 1, sizeof h, f);
	fclose(f);
	if (n < sizeof h || memcmp(h, "\177ELF", 4) != 0) {
		fprintf(stderr, "cdpr-simavr: %s is not an ELF file\n", path);
		return -1;
	}
	/* ELFCLASS32, little-endian, e_machine at offset 18 == EM_AVR (83) */
	if (h[4] != 1 || h[5] != 1 || (h[18] | h[19] << 8) != 83) {
		fprintf(stderr, "cdpr-simavr: %s is not a 32-bit AVR ELF (wrong target?)\n", path);
		return -1;
	}
	return 0;
}

static const char *state_name(int s) {
	switch (s) {
	case cpu_Running: return "running";
	case cpu_Sleeping: return "sleeping";
	case cpu_Done: return "halted";
	case cpu_Crashed: return "crashed";
	default: return "other";
	}
}

int main(int argc, char **argv) {
	const char *elf_path = NULL, *usart1_tty = NULL;
	double stop_after_s = 0;
	int throttle = 1, gdb_port = 0;
	const char *profile_path = NULL;
	uint32_t leaf_lo[64], leaf_hi[64];
	int leaves = 0;

	for (int i = 1; i < argc; i++) {
		const char *a = argv[i];
		if (!strcmp(a, "--usart1") && i + 1 < argc) {
			usart1_tty = argv[++i];
		} else if (!strcmp(a, "--seconds") && i + 1 < argc) {
			char *end;
			stop_after_s = strtod(argv[++i], &end);
			if (*end || stop_after_s <= 0) {
				fprintf(stderr, "cdpr-simavr: --seconds wants a positive number, got '%s'\n", argv[i]);
				return 2;
			}
		} else if (!strcmp(a, "--no-throttle")) {
			throttle = 0;
		} else if (!strcmp(a, "--gdb") && i + 1 < argc) {
			gdb_port = atoi(argv[++i]);
			if (gdb_port <= 0 || gdb_port > 65535) {
				fprintf(stderr, "cdpr-simavr: --gdb wants a TCP port, got '%s'\n", argv[i]);
				return 2;
			}
		} else if (!strcmp(a, "--profile") && i + 1 < argc) {
			profile_path = argv[++i];
		} else if (!strcmp(a, "--leaf") && i + 1 < argc) {
			char *end;
			const char *v = argv[++i];
			if (leaves == 64) {
				fprintf(stderr, "cdpr-simavr: at most 64 --leaf ranges\n");
				return 2;
			}
			leaf_lo[leaves] = (uint32_t)strtoul(v, &end, 16);
			leaf_hi[leaves] = *end == ':' ? (uint32_t)strtoul(end + 1, &end, 16) : 0;
			if (*end || leaf_hi[leaves] <= leaf_lo[leaves]) {
				fprintf(stderr, "cdpr-simavr: --leaf wants LO:HI in hex with HI > LO, got '%s'\n", v);
				return 2;
			}
			leaves++;
		} else if (!strcmp(a, "-v")) {
			log_level = LOG_TRACE;
		} else if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
			usage(stdout, argv[0]);
			return 0;
		} else if (a[0] == '-' || elf_path) {
			fprintf(stderr, "cdpr-simavr: unexpected argument '%s'\n", a);
			usage(stderr, argv[0]);
			return 2;
		} else {
			elf_path = a;
		}
	}
	if (!elf_path) {
		usage(stderr, argv[0]);
		return 2;
	}
	avr_global_logger_set(stderr_logger);
	if (check_elf(elf_path) != 0)
		return 2;

	elf_firmware_t fw;
	memset(&fw, 0, sizeof fw);
	if (elf_read_firmware(elf_path, &fw) != 0 || fw.flashsize == 0) {
		fprintf(stderr, "cdpr-simavr: cannot load firmware ELF %s (no loadable .text?)\n", elf_path);
		return 2;
	}
	avr_t *avr = avr_make_mcu_by_name(MCU);
	if (!avr) {
		fprintf(stderr, "cdpr-simavr: this libsimavr has no " MCU "\n");
		return 2;
	}
	avr_init(avr);
	avr->log = log_level;
	fw.frequency = F_CPU; /* our ELFs carry no .mmcu section; the board is fixed */
	avr_load_firmware(avr, &fw);
	avr->sleep = no_sleep;
	/* With ISCn = 00 (the reset value: low level), simavr re-checks an INTn pin on every cycle
	 * while it is low, even with the interrupt disabled; a firmware driving such a pin low (an
	 * output, a LED) then never fast-forwards through sleep and runs below real time. Level mode
	 * then behaves like falling-edge mode, which only a firmware using level INTs would notice. */
	for (int i = 0; i < 8; i++)
		avr_extint_set_strict_lvl_trig(avr, i, 0);

	static bridge_t br[2];
	br[0].name = '0';
	br[1].name = '1';
	if (bridge_open_pty(&br[0]) != 0)
		return 2;
	if (usart1_tty ? bridge_open_tty(&br[1], usart1_tty) != 0 : bridge_open_pty(&br[1]) != 0)
		return 2;
	for (int i = 0; i < 2; i++)
		if (bridge_attach(&br[i], avr) != 0)
			return 2;
	printf("usart0 %s\nusart1 %s\n", br[0].path, br[1].path);
	fflush(stdout);

	if (gdb_port) {
		avr->gdb_port = gdb_port;
		avr->state = cpu_Stopped;
		if (avr_gdb_init(avr) != 0) {
			fprintf(stderr, "cdpr-simavr: cannot listen for gdb on port %d\n", gdb_port);
			return 2;
		}
		fprintf(stderr, "cdpr-simavr: waiting for avr-gdb on port %d\n", gdb_port);
	}

	struct sigaction sa;
	memset(&sa, 0, sizeof sa);
	sa.sa_handler = on_signal;
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	signal(SIGPIPE, SIG_IGN);

	avr_cycle_timer_register(avr, SLICE_CYCLES, slice_timer, NULL);

	const avr_cycle_count_t stop_cycle =
		stop_after_s > 0 ? (avr_cycle_count_t)(stop_after_s * F_CPU) : 0;
	const int64_t t0 = now_ns();
	int64_t base_ns = t0;            /* wall time at which simulated cycle base_cycle is due */
	avr_cycle_count_t base_cycle = avr->cycle;
	int64_t busy_ns = 0;             /* wall time spent inside avr_run() */
	int state = avr->state;
	struct pollfd pfd[2] = {{.fd = br[0].fd, .events = POLLIN}, {.fd = br[1].fd, .events = POLLIN}};

	/* --profile: cycles by flash byte address, and leaf time by the caller's return address */
	uint64_t *prof = NULL, *callers = NULL;
	const uint32_t flash_bytes = 256u * 1024u;
	if (profile_path) {
		prof = calloc(flash_bytes / 2, sizeof *prof);
		callers = calloc(flash_bytes / 2, sizeof *callers);
		if (!prof || !callers) {
			fprintf(stderr, "cdpr-simavr: no memory for --profile\n");
			return 2;
		}
	}

	while (!stop_requested) {
		const avr_cycle_count_t slice_end = avr->cycle + SLICE_CYCLES;
		const int64_t r0 = now_ns();
		while (avr->cycle < slice_end && !stop_requested) {
			const uint32_t pc = avr->pc;
			const avr_cycle_count_t c0 = avr->cycle;
			state = avr_run(avr);
			if (prof && pc < flash_bytes) {
				const uint64_t spent = avr->cycle - c0;
				prof[pc / 2] += spent;
				for (int l = 0; l < leaves; l++) {
					if (pc >= leaf_lo[l] && pc < leaf_hi[l]) {
						const uint32_t ret = caller_of(avr, leaf_lo, leaf_hi, leaves);
						if (ret && ret < flash_bytes)
							callers[ret / 2] += spent;
						break;
					}
				}
			}
			if (state == cpu_Done || state == cpu_Crashed)
				break;
		}
		busy_ns += now_ns() - r0;
		for (int i = 0; i < 2; i++)
			bridge_service(&br[i]);
		if (state == cpu_Done || state == cpu_Crashed)
			break;
		if (stop_cycle && avr->cycle >= stop_cycle)
			break;
		if (!throttle)
			continue;
		/* wall time at which the simulation reaches its current cycle, were it exactly real time */
		const int64_t due_ns = base_ns + (int64_t)((avr->cycle - base_cycle) * 1000000000ULL / F_CPU);
		int64_t ahead_ns = due_ns - now_ns();
		if (ahead_ns < -MAX_LAG_NS) {
			base_ns = now_ns();
			base_cycle = avr->cycle;
		}
		/* wait out the lead, but wake as soon as a tty has input for the firmware */
		pfd[0].fd = br[0].fd;
		pfd[1].fd = br[1].fd;
		while (ahead_ns > 0 && !stop_requested) {
			struct timespec ts = {.tv_sec = ahead_ns / 1000000000LL, .tv_nsec = ahead_ns % 1000000000LL};
			/* a tty whose input the harness has no room for is not waited on, or poll would spin */
			pfd[0].events = br[0].in_len < IN_BUF || br[0].in_pos > IN_BUF / 2 ? POLLIN : 0;
			pfd[1].events = br[1].in_len < IN_BUF || br[1].in_pos > IN_BUF / 2 ? POLLIN : 0;
			if (ppoll(pfd, 2, &ts, NULL) > 0) {
				int input = 0;
				for (int i = 0; i < 2; i++) {
					/* a hung-up tty (the other end of a --usart1 tty closed) stays readable
					 * for ever: read what is left, then stop waiting on it for this lead,
					 * or the harness would run ahead of real time */
					if (pfd[i].revents & (POLLHUP | POLLERR | POLLNVAL))
						pfd[i].fd = -1;
					else if (pfd[i].revents & POLLIN)
						input = 1;
				}
				for (int i = 0; i < 2; i++)
					bridge_service(&br[i]);
				if (input)
					break;
			}
			ahead_ns = due_ns - now_ns();
		}
	}

	/* Flush the last output and let the clients read it before the ptys close: closing a pty's
	 * master discards what its slave has not read yet, e.g. the panic marker the firmware sent just
	 * before halting. Bounded, for a client that never reads. */
	const int64_t linger_end = now_ns() + LINGER_NS;
	for (;;) {
		int pending = 0;
		for (int i = 0; i < 2; i++) {
			bridge_service(&br[i]);
			int unread = 0;
			if (br[i].out_len ||
			    (br[i].slave_fd >= 0 && ioctl(br[i].slave_fd, FIONREAD, &unread) == 0 && unread > 0))
				pending = 1;
		}
		if (!pending || now_ns() >= linger_end)
			break;
		usleep(1000);
	}
	const double wall_s = (now_ns() - t0) / 1e9;
	const double sim_s = (double)avr->cycle / F_CPU;
	const double ratio = wall_s > 0 ? sim_s / wall_s : 0;
	const double busy = wall_s > 0 ? busy_ns / 1e9 / wall_s : 0;
	if (throttle && ratio < 0.98)
		fprintf(stderr, "cdpr-simavr: the simulation ran slower than real time: %.3f simulated s per wall s\n",
			ratio);
	if (state == cpu_Done)
		fprintf(stderr, "cdpr-simavr: the firmware halted (sleep with interrupts off, e.g. its panic handler) at cycle %llu, pc 0x%05x\n",
			(unsigned long long)avr->cycle, (unsigned)avr->pc);
	if (state == cpu_Crashed)
		fprintf(stderr, "cdpr-simavr: the firmware crashed at cycle %llu, pc 0x%05x\n",
			(unsigned long long)avr->cycle, (unsigned)avr->pc);
	printf("exit cycles=%llu sim_s=%.6f wall_s=%.6f realtime_ratio=%.4f busy=%.4f dropped0=%llu dropped1=%llu state=%s fed0=%llu fed1=%llu\n",
		(unsigned long long)avr->cycle, sim_s, wall_s, ratio, busy, br[0].dropped, br[1].dropped,
		state_name(state), br[0].injected, br[1].injected);
	fflush(stdout);
	if (prof) {
		FILE *pf = fopen(profile_path, "w");
		if (!pf) {
			fprintf(stderr, "cdpr-simavr: cannot write --profile %s\n", profile_path);
		} else {
			for (uint32_t w = 0; w < flash_bytes / 2; w++) {
				if (prof[w])
					fprintf(pf, "%x %llu\n", w * 2, (unsigned long long)prof[w]);
				if (callers[w])
					fprintf(pf, "caller %x %llu\n", w * 2, (unsigned long long)callers[w]);
			}
			fclose(pf);
		}
	}
	avr_terminate(avr);
	return (state == cpu_Done || state == cpu_Crashed) ? 1 : 0;
}
