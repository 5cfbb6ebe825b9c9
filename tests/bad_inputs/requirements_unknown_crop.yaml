name: unknown_crop
crop: maze
spacing: 14 cm
forward_speed: 6 km/h
