std_msgs/Header header
TargetDetection[] detections
