#!/usr/bin/python3
"""A Modbus TCP server written with pymodbus (Debian python3-pymodbus 3.0), the independent
implementation the C++ client is checked against. Serves the mast sensor's register block and
prints "PORT <n>" once it listens on an ephemeral loopback port; exits when stdin closes.

Register contents (zero-based protocol addresses, unit 3):
  input registers 0..3    = 1234, 0xFF06 (-250), 523, 0x000F   (1.234 m, -2.50 deg, 52.3 bar, ok)
  holding registers 40..43 = 1, 2, 3, 4
Anything else is unmapped: pymodbus answers ILLEGAL DATA ADDRESS (exception 2).
"""
import asyncio
import sys

from pymodbus.datastore import (ModbusSequentialDataBlock, ModbusServerContext,
                                ModbusSlaveContext)
from pymodbus.server.async_io import ModbusTcpServer

UNIT = 3


async def main():
    slave = ModbusSlaveContext(
        ir=ModbusSequentialDataBlock(0, [1234, 0xFF06, 523, 0x000F]),
        hr=ModbusSequentialDataBlock(40, [1, 2, 3, 4]),
        zero_mode=True)
    context = ModbusServerContext(slaves={UNIT: slave}, single=False)
    server = ModbusTcpServer(context, address=("127.0.0.1", 0))
    task = asyncio.create_task(server.serve_forever())
    await server.serving
    port = server.server.sockets[0].getsockname()[1]
    print(f"PORT {port}", flush=True)
    loop = asyncio.get_running_loop()
    await loop.run_in_executor(None, sys.stdin.read)  # until the test closes our stdin
    await server.server_close()
    task.cancel()


if __name__ == "__main__":
    asyncio.run(main())
