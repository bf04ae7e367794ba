scenarios:
  - name: a
    criteria_by_target:
      standin: {rms_fin_error_deg_max: 0.1}
