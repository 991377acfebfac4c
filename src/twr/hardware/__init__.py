"""What sits between the law and the robot: DC gear motors and their driver (:mod:`.motor`),
the gyro, accelerometer and encoders (:mod:`.instruments`), measurement noise and delay
(:mod:`.sensing`), the estimators (:mod:`.estimators`) and the wheels' contact with the floor
(:mod:`.contact`)."""
