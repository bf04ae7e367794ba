add_subdirectory(finhil)
