# Prometheus (Spaceport America Cup, 2022-06-24): the team's simulation inputs, not measurements.
# Use: airdrop import altus-metrum 2022-06-24-serial-6583-flight-0003-TeleMega.csv \
#        --vehicle validation/vehicles/prometheus.yaml --out prometheus
name: Prometheus (Spaceport America Cup 2022)
source:
  - "RocketPy project, data/rockets/prometheus (MIT): team values."
  - "16.9 kg in descent; drogue 24 in, Cd 1.6 (Cd*S 0.467 m2) at apogee; main 72 in, Cd 2.2 (Cd*S 5.78 m2)"
  - "at 457 m above the pad (the altimeter's barometric setting)."
  - "inertia_kgm2 / reference_area_m2: a 3 m, 155 mm tube of that mass (plausible, not measured)."
  - "ground_altitude_m: the team's pad elevation 1401 m MSL (the GPS reads ~1394 m there)."
  - "offset_m 0.5 (each canopy behind the centre of mass, as a rigid riser): plausible for a short shock cord, not measured."
mass_kg: 16.9
inertia_kgm2: [0.05075, 12.68, 12.68]
reference_area_m2: 0.01887
cd: 0.0
ground_altitude_m: 1401.0
drogue: {cd: 1.6, cds_m2: 0.467, offset_m: 0.5}
main: {cd: 2.2, cds_m2: 5.78, deploy_agl_m: 457.0, offset_m: 0.5}
