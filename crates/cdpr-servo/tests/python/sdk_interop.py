"""Feetech's own Python SDK (feetech-servo-sdk 1.0.0, module scservo_sdk) against our virtual bus.

Usage: python sdk_interop.py PORT ID [ID ...]
Pings, reads, writes, sync-writes and sync-reads every ID over PORT and checks that each value read
back is the value written. Prints one line per check; exits non-zero on the first mismatch.
"""
import sys

import scservo_sdk as sdk

ADDR_ACC, ADDR_GOAL_POS, ADDR_GOAL_SPEED, ADDR_PRESENT = 41, 42, 46, 56
MODEL = 2568  # cdpr_servo::virtual_servo::DEFAULT_MODEL


def fail(msg):
    print("FAIL " + msg, flush=True)
    sys.exit(1)


def check(ok, msg):
    if not ok:
        fail(msg)
    print("ok   " + msg, flush=True)


def sm15(v):
    """Sign-magnitude, sign at bit 15 (ref §3), as the SDK's SCS_TOSCS does."""
    return sdk.SCS_TOSCS(v, 15)


def main():
    port_name, ids = sys.argv[1], [int(a) for a in sys.argv[2:]]
    port = sdk.PortHandler(port_name)
    check(port.openPort(), "openPort " + port_name)
    check(port.setBaudRate(1000000), "setBaudRate 1000000")
    ph = sdk.PacketHandler(0)  # protocol_end 0: SMS/STS little-endian

    for i in ids:
        model, res, err = ph.ping(port, i)
        check(res == sdk.COMM_SUCCESS and err == 0 and model == MODEL, "ping %d -> model %d (res %d, err %d)" % (i, model, res, err))

    # Unicast WRITE and READ, 1 and 2 bytes, including a negative (sign-magnitude) goal.
    for i in ids:
        res, err = ph.write1ByteTxRx(port, i, ADDR_ACC, 10 + i)
        check(res == sdk.COMM_SUCCESS and err == 0, "write1Byte id %d acc" % i)
        v, res, err = ph.read1ByteTxRx(port, i, ADDR_ACC)
        check(res == sdk.COMM_SUCCESS and v == 10 + i, "read1Byte id %d acc = %d" % (i, v))
        goal = -1000 * i
        res, err = ph.write2ByteTxRx(port, i, ADDR_GOAL_POS, sm15(goal))
        check(res == sdk.COMM_SUCCESS and err == 0, "write2Byte id %d goal %d" % (i, goal))
        raw, res, err = ph.read2ByteTxRx(port, i, ADDR_GOAL_POS)
        check(res == sdk.COMM_SUCCESS and sdk.SCS_TOHOST(raw, 15) == goal, "read2Byte id %d goal = %d" % (i, sdk.SCS_TOHOST(raw, 15)))

    # GroupSyncWrite of goal position + time + speed (6 bytes at 42), then GroupSyncRead of the same block.
    gsw = sdk.GroupSyncWrite(port, ph, ADDR_GOAL_POS, 6)
    want = {}
    for i in ids:
        pos, speed = 500 * i, 100 * i
        want[i] = (pos, 0, speed)
        p, s = sm15(pos), sm15(speed)
        data = [sdk.SCS_LOBYTE(p), sdk.SCS_HIBYTE(p), 0, 0, sdk.SCS_LOBYTE(s), sdk.SCS_HIBYTE(s)]
        check(gsw.addParam(i, data), "GroupSyncWrite.addParam %d" % i)
    check(gsw.txPacket() == sdk.COMM_SUCCESS, "GroupSyncWrite.txPacket")

    gsr = sdk.GroupSyncRead(port, ph, ADDR_GOAL_POS, 6)
    for i in ids:
        check(gsr.addParam(i), "GroupSyncRead.addParam %d" % i)
    res = gsr.txRxPacket()
    check(res == sdk.COMM_SUCCESS, "GroupSyncRead.txRxPacket (res %d)" % res)
    for i in ids:
        check(gsr.isAvailable(i, ADDR_GOAL_POS, 6), "GroupSyncRead.isAvailable %d" % i)
        pos = sdk.SCS_TOHOST(gsr.getData(i, ADDR_GOAL_POS, 2), 15)
        time = gsr.getData(i, ADDR_GOAL_POS + 2, 2)
        speed = sdk.SCS_TOHOST(gsr.getData(i, ADDR_GOAL_SPEED, 2), 15)
        check((pos, time, speed) == want[i], "sync-read id %d goal block = %r" % (i, (pos, time, speed)))

    # The 15-byte feedback block through GroupSyncRead: voltage and temperature of the default plant.
    fb = sdk.GroupSyncRead(port, ph, ADDR_PRESENT, 15)
    for i in ids:
        fb.addParam(i)
    check(fb.txRxPacket() == sdk.COMM_SUCCESS, "GroupSyncRead feedback block")
    for i in ids:
        volt, temp = fb.getData(i, 62, 1), fb.getData(i, 63, 1)
        check((volt, temp) == (120, 30), "feedback id %d voltage %d temperature %d" % (i, volt, temp))

    port.closePort()
    print("PASS", flush=True)


if __name__ == "__main__":
    main()
