# hil_io — filled in by its owner
