#!/usr/bin/env bash
# Runs the mps2-an386 firmware in QEMU, headless, in the foreground until killed (SIGTERM/SIGINT).
#   qemu-mps2.sh ELF [BUS_TTY]
# UART0 (the host link) goes to a new pty; UART1 (the servo bus) to a new pty, which with BUS_TTY (an
# existing tty such as the pty of `cdpr-cli mock-bus`) socat bridges to it, both ends raw. Not QEMU's
# own `-serial /dev/pts/N`: QEMU sets such a tty up without clearing ISIG (bytes 0x03, 0x1a and 0x1c
# become signals and vanish) and with output processing on, which corrupts binary servo frames.
# Prints one line per UART on stdout, as soon as it is known, then nothing else:
#   host /dev/pts/N
#   bus /dev/pts/M
# QEMU's own messages go to stderr. QEMU polls a new pty for a reader about once a second and drops
# what the guest sends until it sees one, so open the host pty and wait ~1 s before relying on it.
# No -icount: the guest's timers run on the host's clock, as the simulated servos on the bus do.
set -euo pipefail

if [[ $# -lt 1 || $# -gt 2 ]]; then
    echo "usage: $0 ELF [BUS_TTY]" >&2
    exit 2
fi
elf=$1
bus=${2:-}
[[ -f $elf ]] || { echo "$0: no such ELF: $elf" >&2; exit 2; }
if [[ -n $bus ]]; then
    [[ -c $bus ]] || { echo "$0: not a tty: $bus" >&2; exit 2; }
    command -v socat >/dev/null || { echo "$0: BUS_TTY needs socat (apt-get install socat)" >&2; exit 2; }
fi

# QEMU announces each pty on stdout as "char device redirected to /dev/pts/N (label serialK)";
# serial0 is UART0, serial1 UART1 (the order of -serial). Anything else QEMU prints goes to stderr.
announce() {
    local re='^char device redirected to ([^ ]+) \(label serial([01])\)$' line socat_pid=
    while IFS= read -r line; do
        if [[ $line =~ $re ]]; then
            if [[ ${BASH_REMATCH[2]} == 0 ]]; then
                echo "host ${BASH_REMATCH[1]}"
            elif [[ -n $bus ]]; then
                socat FILE:"${BASH_REMATCH[1]}",raw,echo=0 FILE:"$bus",raw,echo=0 &
                socat_pid=$!
                echo "bus $bus"
            else
                echo "bus ${BASH_REMATCH[1]}"
            fi
        else
            echo "$line" >&2
        fi
    done
    # QEMU is gone (its output closed): so is the bridge.
    [[ -z $socat_pid ]] || kill "$socat_pid" 2>/dev/null || true
}

# exec: QEMU gets the script's PID, so stopping the script stops QEMU.
exec qemu-system-arm -M mps2-an386 -nodefaults -display none -monitor none -nic none \
    -serial pty -serial pty -kernel "$elf" > >(announce)
