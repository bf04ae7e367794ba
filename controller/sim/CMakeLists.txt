# finhil::sim — the in-process closed loop (emulator + controller in one process) and the paper's scenario
# table. The only library that links both finhil::plant and finhil::controller; the controller library itself
# knows only the actuator's description (finhil::plant_model).
finhil_library(NAME finhil_sim ALIAS finhil::sim
  SOURCES src/closed_loop.cpp)
target_link_libraries(finhil_sim PUBLIC finhil::controller finhil::plant)
