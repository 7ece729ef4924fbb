// The source of the objects that make the precompiled headers (cmake/dvlinitBuildSpeed.cmake).
