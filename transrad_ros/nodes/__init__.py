"""ROS 2 nodes: the track's response to a train, and a train simulator that feeds it.

A node module is wiring; what both nodes share is split by concern: ``parameters`` (the
case's and the node's own, with descriptors), ``qos`` (the profiles), ``wire`` (messages
as bytes, stamps) and ``runner`` (start, spin, shut down).
"""
