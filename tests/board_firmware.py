"""Independent re-implementations of board firmware, for tests of the frames the sinks send."""


def smc3_firmware_parser(stream: bytes) -> list[tuple[str, int]]:
    """SMC3.ino's CheckSerial0 + ParseCommand, re-implemented from the firmware, not from frames.py.

    Wait for START_BYTE '['; store the next 4 bytes; if the 4th is END_BYTE ']' the command is
    RxBuffer[0] and the value (RxBuffer[1]*256)+RxBuffer[2]; else count an error; then wait again.
    """
    out, buffer_end, rx = [], -1, [0] * 5
    for byte in stream:
        if buffer_end == -1:
            buffer_end = 0 if byte == ord("[") else -1
            continue
        rx[buffer_end] = byte
        buffer_end += 1
        if buffer_end > 3:
            if rx[3] == ord("]"):
                out.append((chr(rx[0]), rx[1] * 256 + rx[2]))
            buffer_end = -1
    return out
