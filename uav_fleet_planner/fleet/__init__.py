"""The fleet as one description: which nodes, in which namespaces, with which parameters.

:mod:`.description` (ROS-free) builds it; the ``fleet`` runner (:mod:`.runner`), the launch
files in ``launch/`` (:mod:`.ros_launch`) and ``make demo`` all start the graph from it.
"""
