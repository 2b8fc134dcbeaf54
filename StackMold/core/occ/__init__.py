"""The one place for OCP (OpenCASCADE) calls: shapes and exact sections here,
solids and exports beside them. Nothing else in the core imports OCP."""
