# CANopen over SocketCAN (issue 5) lives here.
