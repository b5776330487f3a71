"""The nodes' QoS profiles, chosen here rather than in the nodes (as demo_nodes_py does)."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Odometry out of the train simulator: reliable and deep, so that a 1 kHz burst arrives whole.
ODOMETRY_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
#: State a late subscriber needs at once (grid, parameters, plastic deformation).
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def odometry_qos(reliability):
    """Return the odometry subscription's profile: deep history, the given reliability.

    Parameters
    ----------
    reliability : str
        ``best_effort`` (sensor data: matches every publisher) or ``reliable`` (matches
        reliable publishers only).

    Returns
    -------
    rclpy.qos.QoSProfile
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=ODOMETRY_QOS.depth,
                      reliability=ReliabilityPolicy[reliability.upper()],
                      durability=DurabilityPolicy.VOLATILE)
