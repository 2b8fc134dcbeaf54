<?xml version="1.0" encoding="utf-8"?>
<!DOCTYPE TS>
<TS version="2.1">
<context>
    <name>StackMold</name>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Material:</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>StackMold: a very large mold</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>With SheetThickness {t} mm this mold has about {n} sheets, more than its MaxSheets ({limit}). Every sheet and its props become document objects, and planning and building them may take minutes.

Build it anyway (MaxSheets becomes {n})?</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>New mold from selection</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Make a mold from the selected solids, bodies or meshes (a later part overrides earlier ones where they overlap); each gets a material you can change with Assign material</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Assign material</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Choose the material of the selected source parts (adds them to the mold if needed)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Brush material onto faces</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Paint another material onto the selected faces, a given depth into the part; with no face selected, pick them through the mold in the mold's panel</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Brush material</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Depth into the part (mm):</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Pick faces</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Add component at picked point</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Embed a component (LED, switch, button, speaker...) where you clicked on the model; its fixture holds it</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Add component</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Component:</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Mark high-fidelity faces</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Reproduce the selected faces with a printed insert instead of the stair-stepped sheets (toggles); with no face selected, pick them through the mold in the mold's panel</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Plan the mold</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Slice, search the fewest-cast plan, verify it and rebuild the sheets, props and box</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Find cast direction</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Rank the cast directions and sheet thicknesses of the mold by casts, cures and time; pick one to set CastDirection and SheetThickness and recompute</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Step through the plan</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Show the mold at each step: sheets and props in place, what is cast and what is cast now</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Show or hide the cast preview</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>The object as this mold casts it (stair-stepped, in its materials' colours) beside the original, with the largest deviation in the status; follows thickness and direction</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>largest deviation {d} mm</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>(a new folder, or an earlier StackMold export)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Export into {folder} instead?</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>{n} files written to {folder}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>... and {n} more</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Export laser files</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Write the SVG/DXF laser files, STL, STEP, the manual and the report into a folder</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Export STL</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Write one STL per mold part (for printing or checking) into a folder</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Export STEP</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Write the mold's parts into one STEP assembly</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Open the manual</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Open the step-by-step casting manual of the last export in the web browser</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Preferences...</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/commands.py"/>
        <source>Default sheet thickness, kerf, laser bed size and colour preset of new molds</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/picking.py"/>
        <source>Pick a face of the model (the mold is not pickable while picking)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/picking.py"/>
        <source>Add</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/picking.py"/>
        <source>Pick faces of the model in the 3D view; press again to stop</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/picking.py"/>
        <source>Remove</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/picking.py"/>
        <source>Remove the faces selected in this list</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/picking.py"/>
        <source>Done picking</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/progress_dialog.py"/>
        <source>Cancel</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Sheet thickness</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Layer offset</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Wall margin</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Laser kerf</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Box clearance</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Bed width</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Bed height</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Break-away grid</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Vent diameter</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Mold</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Parts and materials</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Later parts override earlier ones where they overlap.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>none: the built-in library</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Choose a JSON or TOML file of your own materials</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Your materials file</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Cast direction</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Planning time limit</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Brushes</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Paint another material onto faces of the model: press Add and click the faces.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Pick faces of the model to brush with the material below; press again to stop</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Material</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>How far the brushed material reaches into the part</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Depth</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>depth: the given depth into the part; chord: up to the chord of the face</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Mode</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Inserts</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Faces reproduced by a printed insert instead of the stair-stepped sheets.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Pick faces of the model to reproduce with an insert; press again to stop</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Cast preview</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Show the cast</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Show the object as this mold casts it beside the original</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Apply</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Apply the values and recompute the mold, keeping this panel open (Cancel still puts the old values back)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Your materials file could not be read</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>to the chord</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Not planned yet: press Apply or OK to plan.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Largest deviation</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>at</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>mean</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Deviation: not measured yet</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Component</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Id</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Kind</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Size</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Standard size</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Use the kind's standard size from the component library</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Clearance</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Position</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Pick on the model</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Click a face of the model: the component goes there, its axis along the face's outward normal</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Point</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Axis (outward)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Standard size of</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Give the size of the component</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/taskpanels.py"/>
        <source>Picked</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../StackMold/gui/widgets.py"/>
        <source>Not in the material library: pick another material</source>
        <translation type="unfinished"></translation>
    </message>
</context>
</TS>
