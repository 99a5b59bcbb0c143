# Surfaces a tyre can stand on. grip multiplies the tyre's friction; rolling is a rolling
# resistance coefficient added to the tyre's own (force = rolling x normal load); drag is an
# extra speed-proportional drag per wheel (N per (m/s) per kN of load) for soft ground.
# Codes are fixed: the simulator stores surface as these integers.
asphalt:        {code: 0, grip: 1.00, rolling: 0.000, drag: 0.0}
curb:           {code: 1, grip: 0.90, rolling: 0.004, drag: 0.0}
grass:          {code: 2, grip: 0.55, rolling: 0.040, drag: 4.0}
gravel:         {code: 3, grip: 0.50, rolling: 0.150, drag: 25.0}
asphalt_runoff: {code: 4, grip: 0.95, rolling: 0.002, drag: 0.0}
