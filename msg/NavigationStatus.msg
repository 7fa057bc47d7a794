# State of the WedgeBug navigator, published at a steady rate.
uint8 IDLE=0
uint8 TURNING=1           # turning to face the chosen direction
uint8 DRIVING=2           # moving along the chosen direction
uint8 WEDGE_SEARCH=3      # no safe direction in view: turning to adjacent wedges
uint8 BOUNDARY_FOLLOWING=4
uint8 RECOVERING=5        # no progress: backing up to re-plan
uint8 REACHED=6
uint8 UNREACHABLE=7
uint8 STOPPED_STALE=8     # a sensor it needs is stale: holding still
uint8 CANCELLED=9
uint8 TIMED_OUT=10
uint8 TOO_STEEP=11

std_msgs/Header header
uint8 state
string state_name
geometry_msgs/Point goal
float64 distance_to_goal     # m, Euclidean in the planning frame
float64 heading_to_goal      # rad, goal bearing relative to the rover's heading, (-pi, pi]
float64 chosen_heading       # rad, relative direction the planner picked (NaN if none)
string message
