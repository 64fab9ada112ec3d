# sensvla_viz: raster pictures for people (charts, annotated views) written
# as PNG through sensvla_io's codec. Torch-free.
if(NOT SENSVLA_MODEL_ONLY)
  sensvla_library(sensvla_viz SOURCES canvas.cpp font5x7.cpp plot.cpp DEPS sensvla_io)
endif()
