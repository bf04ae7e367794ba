# plant_emulator — filled in by its owner
