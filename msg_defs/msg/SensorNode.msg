# One sensor of the wireless sensor network.
uint32 id                      # sensor id, unique in the scenario
geometry_msgs/Point position   # local ENU frame of the scenario (m)
float64 latitude               # WGS84 (deg)
float64 longitude              # WGS84 (deg)
float32 data_priority          # priority of the data, 1..100
float32 priority               # derived collection priority rho, 1..100 (0 in an update: derive it)
float32 read_cycle_s           # transmission period / read cycle (s)
float32 residual_energy        # 0..1
float32 buffer_fill            # 0..1
uint32 data_bytes              # data waiting in the buffer (bytes)
bool alive                     # false: dead, not to be planned
