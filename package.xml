<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<package format="1" xmlns="https://wiki.freecad.org/Package_Metadata">
  <name>StackMold</name>
  <description>Turns a multi-material 3D model into a multi-stage laser-cut mold: sheets, props, brackets, alignment box and fixtures as exact solids, the fewest-cast casting plan, laser files (SVG/DXF), print files (STL) and an instruction manual.</description>
  <version>0.1.0</version>
  <date>2026-12-14</date>
  <maintainer email="stackmold@users.noreply.github.com">StackMold developers</maintainer>
  <license file="LICENSE">LGPL-2.1-or-later</license>
  <url type="repository" branch="main">https://github.com/stackmold/StackMold</url>
  <url type="bugtracker">https://github.com/stackmold/StackMold/issues</url>
  <url type="readme">https://github.com/stackmold/StackMold/blob/main/README.md</url>
  <icon>resources/icons/StackMold.svg</icon>
  <freecadmin>0.20.0</freecadmin>
  <pythonmin>3.11</pythonmin>
  <tag>mold</tag>
  <tag>casting</tag>
  <tag>laser cutting</tag>
  <tag>multi-material</tag>

  <content>
    <workbench>
      <name>StackMold</name>
      <classname>StackMoldWorkbench</classname>
      <subdirectory>./</subdirectory>
      <icon>resources/icons/StackMold.svg</icon>
      <freecadmin>0.20.0</freecadmin>
      <pythonmin>3.11</pythonmin>
      <!-- Only what the Addon Manager resolves correctly (FreeCAD ships numpy).
           cadquery, cadquery-ocp, shapely, svgwrite and ezdxf, pinned, are
           installed by the workbench itself on its first activation into
           FreeCAD's AdditionalPythonPackages folder (StackMold/installer.py). -->
      <depend type="python">numpy</depend>
    </workbench>
  </content>
</package>
