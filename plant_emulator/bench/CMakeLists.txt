finhil_benchmark(NAME finhil_plant_bench
  SOURCES plant_bench.cpp
  LIBS finhil::plant)
