# Genesis (Faraday Rocketry UPV, EuRoC 2023): the team's simulation inputs, not measurements.
# Use: airdrop import cats flight_data_faraday.csv --gnss gnss_faraday.csv \
#        --vehicle validation/vehicles/genesis.yaml --out genesis
# Weather of that flight (2023-10-12, ~13:00 UTC per RocketPy's example):
#   airdrop import era5 validation/data/era5_euroc_2023/euroc_2023_all_windows.nc \
#     --latitude 39.3899 --longitude -8.2897 --time 2023-10-12T13:00:00Z --out genesis_era5
#   and pass --atmosphere genesis_era5/atmosphere.csv to the cats import.
name: Genesis (Faraday Rocketry UPV, EuRoC 2023)
source:
  - "RocketPy project, data/rockets/genesis and docs/examples/genesis_flight_sim.ipynb (MIT): team values."
  - "9.214 kg in descent (motor casing mass may be missing)."
  - "Parachute Cd*S from the team: drogue 0.285 m2 at apogee, main 1.1 m2 at 870 m AGL (barometric setting);"
  - "only the product is known, so cd = 1.5 is an assumed split (area = Cd*S / 1.5)."
  - "inertia_kgm2 / reference_area_m2: a 2.6 m, 94 mm tube of that mass (plausible, not measured)."
  - "ground_altitude_m: launch site 39.38895 N, 8.28837 W, 160 m MSL (RocketPy's Genesis example)."
  - "offset_m 0.5 (each canopy behind the centre of mass, as a rigid riser): plausible for a short shock cord, not measured."
mass_kg: 9.214
inertia_kgm2: [0.01018, 5.191, 5.191]
reference_area_m2: 0.00694
cd: 0.0
ground_altitude_m: 160.0
drogue: {cd: 1.5, cds_m2: 0.285, offset_m: 0.5}
main: {cd: 1.5, cds_m2: 1.1, deploy_agl_m: 870.0, offset_m: 0.5}
