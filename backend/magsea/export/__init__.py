"""From a design to parts and firmware: CAD solids, bill of materials, datasheet and the
controller as C code. Sits beside ``bench`` and ``db``: it may use the core, never the web
layer, and the CAD kernel (``magsea[cad]``) is imported only where it is needed."""
