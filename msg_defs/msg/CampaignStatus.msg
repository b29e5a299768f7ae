# A campaign of sorties (planner, /fleet/campaign, latched). Times are seconds since the campaign began.
std_msgs/Header header
uint32 sortie                  # the sortie under way, or the next one when none flies
bool flying                    # a sortie is under way
float64 bytes_collected        # delivered to the UAVs so far
float64 bytes_lost             # lost to buffer overflow so far
uint32 overflow_events
uint32 sensors_dead
float64 next_launch_s          # launch of the next sortie (inf once the horizon is reached)
bool finished                  # no sortie flies and the next would launch past the horizon
