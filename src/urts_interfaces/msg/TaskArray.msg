std_msgs/Header header
Task[] tasks
