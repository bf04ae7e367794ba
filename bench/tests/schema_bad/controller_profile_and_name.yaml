# a controller is either a profile or a name (+ params), not both
suite: bad
scenarios:
  - name: a
    duration_s: 1.0
    plant: {card: ../../../config/plant/reference_fin.yaml}
    reference: {kind: constant}
    controller: {profile: ../../../config/controllers/python_pd.yaml, name: pid}
