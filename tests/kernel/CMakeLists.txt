# SocketCAN tests inside User-Mode Linux: see tests/kernel/README.md
