name: impossible_spacing
crop: maize
spacing: 2 cm
forward_speed: 12 km/h
limits: {max_wheel_diameter: 60 mm, drive_speed: {min: 5 rpm, max: 20 rpm}}
