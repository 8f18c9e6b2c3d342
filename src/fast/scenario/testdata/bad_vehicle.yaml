# A vehicle file with one error (scenario_test: errors of a vehicle file named by a scenario).
vehicle: bad
bodies:
  - name: bus
    mass_kg: 10
    mas_kg: 10
    inertia_kg_m2: [1, 1, 1]
