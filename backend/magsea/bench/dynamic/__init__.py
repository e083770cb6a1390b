"""The dynamic bench: motor + driver + element on a board at 1-5 kHz.

``protocol`` (pure: COBS framing with CRC-32, the messages), ``emulator`` (the board on a
pty running the hardware plant in real time), ``link`` (pyserial: handshake, commands,
frames), ``acquisition`` (store every frame before broadcast, safety limits, runs).
"""
