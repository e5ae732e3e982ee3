"""MAVLink 2 vehicle side of the emulator: one module per microservice, all sans-IO.

Each service takes decoded messages (and the wall clock for its timeouts) and returns the
messages to send; `link.VehicleLink` wires them to one vehicle, `sim_vehicle.transport` to
sockets.
"""
